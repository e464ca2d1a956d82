// mocap_bench's main: Google Benchmark's own, after KeepFreedHeapMemory()
// (bench_table.h), so its figures match those of `mocap bench`.
#include <benchmark/benchmark.h>

#include "bench/bench_table.h"

int main(int argc, char** argv) {
  mocap::KeepFreedHeapMemory();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
