// The subcommands of `mocap`. Each Register* adds its CLI11 subcommand with a
// callback that runs the work and returns the exit code through *exit_code:
// 0 success, 1 the work ran but failed its quality gate, 2 bad input or usage.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::app {

void RegisterInfo(CLI::App& app, int* exit_code);
void RegisterConvert(CLI::App& app, int* exit_code);
void RegisterDemo(CLI::App& app, int* exit_code);
void RegisterStudio(CLI::App& app, int* exit_code);
void RegisterSolve(CLI::App& app, int* exit_code);
void RegisterCalibrate(CLI::App& app, int* exit_code);
void RegisterTriangulate(CLI::App& app, int* exit_code);
void RegisterTrack(CLI::App& app, int* exit_code);
void RegisterLabel(CLI::App& app, int* exit_code);
void RegisterRig(CLI::App& app, int* exit_code);
void RegisterRetarget(CLI::App& app, int* exit_code);
void RegisterPlay(CLI::App& app, int* exit_code);
void RegisterRun(CLI::App& app, int* exit_code);
void RegisterReport(CLI::App& app, int* exit_code);
void RegisterBench(CLI::App& app, int* exit_code);
void RegisterBatch(CLI::App& app, int* exit_code);

// Prints a failed status as one line on stderr and returns 2.
int ReportError(const std::string& message);

}  // namespace mocap::app
