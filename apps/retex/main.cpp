// retex <command> [options]. Exit codes: 0 success, 1 runtime failure, 2 bad input.
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/log.h"

namespace {

// "error: <what> (<file/flag>)", further lines of detail after it.
int reportError(const std::exception& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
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
      std::fprintf(stderr, "error: unknown command '%s' (command line; see 'retex --help')\n", argv[1]);
      return 2;
    }
    std::fprintf(stderr, "error: %s (command line; see 'retex --help')\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "error: out of host memory\n");
    return 1;
  } catch (const std::exception& e) {
    return reportError(e);
  }
  return 0;
}
