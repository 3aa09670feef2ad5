// retex <command> [options]. Exit codes: 0 success, 1 runtime failure, 2 bad input.
#include <algorithm>
#include <cstdio>
#include <string>
#include <string_view>
#include <iostream>

#include <opencv2/core.hpp>

#include "commands.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/log.h"

namespace {

// "error: <what> (<file/flag>)", further lines of detail after it. Each line is made safe
// for a terminal (escape sequences, bytes of invalid UTF-8 from a file name or a file's
// contents as \xNN; tabs of a build log and backslashes kept).
int reportError(const std::exception& e) {
  const std::string text = e.what();
  std::string out;
  for (size_t start = 0; start <= text.size();) {
    const size_t nl = std::min(text.find('\n', start), text.size());
    std::string line = retex::sanitized(std::string_view(text).substr(start, nl - start), 1 << 20, false);
    for (size_t at; (at = line.find("\\x09")) != std::string::npos;) line.replace(at, 4, "\t");
    out += line;
    if (nl < text.size()) out += '\n';
    start = nl + 1;
  }
  std::fprintf(stderr, "error: %s\n", out.c_str());
  return retex::exitCodeFor(e);
}

}  // namespace

int main(int argc, char** argv) {
  // First, before any thread exists: SIGINT / SIGTERM stop the work cleanly (exit 130 / 143).
  retex::installInterruptHandling();
  CLI::App app{"retex: real textures on things (OpenCL texture transfer, synthesis, retexturing)", "retex"};
  app.set_version_flag("--version", std::string("retex ") + RETEX_VERSION);
  app.require_subcommand(1);
  app.footer("Run 'retex <command> --help' for a command's options and an example.");
  retex::app::addDevicesCommand(app);
  retex::app::addDemoCommand(app);
  retex::app::addInfoCommand(app);
  retex::app::addConvertCommand(app);
  retex::app::addRenderCommand(app);
  retex::app::addInpaintCommand(app);
  retex::app::addUvCommand(app);
  retex::app::addSynthCommand(app);
  retex::app::addRetextureCommand(app);
  retex::app::addTransferCommand(app);
  retex::app::addPropagateCommand(app);
  retex::app::addFlowCommand(app);
  retex::app::addTrackCommand(app);
  retex::app::addVolumeCommand(app);
  retex::app::addBatchCommand(app);
  retex::app::addColorizeCommand(app);
  retex::app::addInsertCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // CLI11 checks "a subcommand is required" before unexpected words: name the unknown command.
    if (app.get_subcommands().empty() && argc > 1 && argv[1][0] != '-') {
      std::fprintf(stderr, "error: unknown command '%s' (command line)\nrun 'retex --help' for usage\n", argv[1]);
      return 2;
    }
    // A usage error points to the help of the (sub)command it happened in.
    std::string command = "retex";
    for (const CLI::App* at = &app; !at->get_subcommands().empty();) {
      at = at->get_subcommands().front();
      command += " " + at->get_name();
    }
    std::fprintf(stderr, "error: %s (command line)\nrun '%s --help' for usage\n", e.what(), command.c_str());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "error: out of host memory (an allocation failed; try a smaller input)\n");
    return 1;
  } catch (const cv::Exception& e) {
    // OpenCV's own text is a multi-line dump naming its sources: say what it means.
    if (e.code == cv::Error::StsNoMem) {
      std::fprintf(stderr, "error: out of host memory (OpenCV could not allocate in %s; try a smaller input)\n",
                   e.func.c_str());
    } else {
      std::fprintf(stderr, "error: internal error in OpenCV's %s: %s\n", e.func.c_str(),
                   retex::sanitized(e.err, 200).c_str());
    }
    return 1;
  } catch (const std::exception& e) {
    return reportError(e);
  }
  return 0;
}
