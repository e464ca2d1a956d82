// `mocap convert IN OUT`: between formats of one kind, by extension.
#include "app/commands.h"
#include "app/units.h"
#include "data/formats.h"

namespace mocap::app {

void RegisterConvert(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("convert",
                                 "Convert between formats of one kind: C3D <-> TRC (markers), "
                                 "BVH <-> glTF/GLB (skeleton + motion)");
  auto in = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto units = std::make_shared<std::string>();
  cmd->add_option("IN", *in, "Input file")->required();
  cmd->add_option("OUT", *out, "Output file (its extension picks the format; written atomically)")->required();
  cmd->add_option("--units", *units, kUnitsHelp);
  cmd->callback([=]() {
    double metres_per_unit = 0.0;
    if (!ParseMetresPerUnit(*units, &metres_per_unit)) {
      *exit_code = ReportError("--units: '" + *units + "' is not m, cm, mm, in, cmu or a positive number");
      return;
    }
    const FileKind from = KindOfFile(*in), to = KindOfFile(*out);
    if (from != FileKind::kMarkers && from != FileKind::kAnimation) {
      *exit_code = ReportError(*in + ": cannot convert this kind of file (expected .c3d .trc .bvh .glb .gltf)");
      return;
    }
    if (to != from) {
      *exit_code = ReportError(*out + ": cannot convert " +
                               (from == FileKind::kMarkers ? std::string("markers") : std::string("an animation")) +
                               " into this format (markers: .c3d .trc; animations: .bvh .glb .gltf)");
      return;
    }
    Status status;
    if (from == FileKind::kMarkers) {
      MarkerTrajectories markers;
      status = ReadMarkerFile(*in, &markers);
      if (status.ok()) status = WriteMarkerFile(*out, markers);
    } else {
      Animation animation;
      status = ReadAnimationFile(*in, &animation, metres_per_unit);
      if (status.ok()) status = WriteAnimationFile(*out, animation);
    }
    *exit_code = status.ok() ? 0 : ReportError(status.message());
  });
}

}  // namespace mocap::app
