// `mocap`: the command line. Thin: parses arguments and calls the modules.
#include <Eigen/Core>
#include <iostream>

#include "app/commands.h"
#include "playback/gl_context.h"

namespace mocap::app {

int ReportError(const std::string& message) {
  std::cerr << "mocap: " << message << "\n";
  return 2;
}

}  // namespace mocap::app

int main(int argc, char** argv) {
  CLI::App app{"mocap: optical motion capture, from marker footage to animation"};
  app.require_subcommand(0, 1);
  bool version = false;
  app.add_flag("--version", version, "Print the version and the library versions it was built with");
  int exit_code = 0;
  mocap::app::RegisterInfo(app, &exit_code);
  mocap::app::RegisterConvert(app, &exit_code);
  mocap::app::RegisterDemo(app, &exit_code);
  mocap::app::RegisterStudio(app, &exit_code);
  mocap::app::RegisterSolve(app, &exit_code);
  mocap::app::RegisterCalibrate(app, &exit_code);
  mocap::app::RegisterTriangulate(app, &exit_code);
  mocap::app::RegisterTrack(app, &exit_code);
  mocap::app::RegisterLabel(app, &exit_code);
  mocap::app::RegisterRig(app, &exit_code);
  mocap::app::RegisterRetarget(app, &exit_code);
  mocap::app::RegisterPlay(app, &exit_code);
  mocap::app::RegisterRun(app, &exit_code);
  mocap::app::RegisterReport(app, &exit_code);
  mocap::app::RegisterBench(app, &exit_code);
  mocap::app::RegisterBatch(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // Usage errors: one line, exit 2 (the contract's "bad input or usage").
    std::cerr << "mocap: " << e.what() << " (see mocap --help)\n";
    return 2;
  }
  if (version) {
    std::cout << "mocap " << MOCAP_VERSION << "\n"
              << "  OpenCV " << MOCAP_OPENCV_VERSION << "\n"
              << "  Ceres " << MOCAP_CERES_VERSION << "\n"
              << "  OSMesa API " << MOCAP_MESA_VERSION << "\n"
              << "  Eigen " << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION << "\n";
    {
      // The Mesa that renders is the one loaded now: ask it.
      std::unique_ptr<mocap::GlContext> context;
      if (mocap::GlContext::Create(16, 16, &context).ok())
        std::cout << "  OpenGL " << context->version_string() << " on " << context->renderer_string() << "\n";
      else
        std::cout << "  OpenGL: no offscreen context could be created\n";
    }
    return 0;
  }
  if (app.get_subcommands().empty()) {
    std::cout << app.help();
    return 0;
  }
  return exit_code;
}
