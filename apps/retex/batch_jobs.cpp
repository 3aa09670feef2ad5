#include "batch_jobs.h"

#include <cstdio>
#include <new>

#include <opencv2/core.hpp>

#include "commands.h"
#include "core/error.h"

namespace retex::app {

// One line per command. A later command (colorize, retexture video, volume) is one more line.
const std::vector<BatchCommand>& batchCommands() {
  static const std::vector<BatchCommand> table{
      {"synth", addSynthCommand,
       {"--exemplar", "--source-guide", "--target-guide", "--exemplar-control", "--target-control", "--orientation"},
       {{"-o", "output.png", true}, {"--keep-intermediates", "intermediates", false}},
       ""},
      {"inpaint", addInpaintCommand, {"--image", "--mask", "--source"},
       {{"-o", "output.png", true}, {"--keep-intermediates", "intermediates", false}}, ""},
      {"retexture image", addRetextureCommand, {"--image", "--mask", "--scribbles", "--texture", "--normals", "--uv"},
       {{"-o", "output.png", true}, {"--save-uv", "uv.exr", false}, {"--keep-intermediates", "intermediates", false}},
       ""},
      {"transfer", addTransferCommand, {"--image", "--shape", "--collection", "--camera"},
       {{"-o", "out", true}, {"--keep-intermediates", "intermediates", false}}, "renders/estimated_view.png"},
      {"propagate", addPropagateCommand, {"--from", "--shapes"}, {{"-o", "out", true}},
       "{--shapes.stem}/renders/estimated_view.png"},
      {"render", addRenderCommand, {"--mesh", "--camera", "--texture"}, {{"-o", "render.png", true}}, ""},
      // "--mask-key:" : the value is K:file, the file an input.
      {"retexture video", addRetextureCommand,
       {"--video", "--texture", "--corrections", "--mask-key:", "--scribbles-key:"},
       {{"-o", "frames", true}, {"--save-uv", "uv", false}, {"--keep-intermediates", "intermediates", false}},
       "frame_000000.png"},
      {"insert", addInsertCommand, {"--from", "--image", "--object", "--texture", "--from-shape", "--lights"},
       {{"-o", "edited.png", true}, {"--keep-intermediates", "intermediates", false}}, ""},
      {"colorize", addColorizeCommand, {"--image", "--shape", "--mask", "--camera"},
       {{"-o", "out", true}, {"--keep-intermediates", "intermediates", false}}, "renders/estimated_view.png"},
  };
  return table;
}

const BatchCommand* findBatchCommand(const std::string& name) {
  for (const auto& c : batchCommands())
    if (c.name == name) return &c;
  return nullptr;
}

namespace {

// Words of the command name: "retexture image" -> {"retexture", "image"}.
std::vector<std::string> words(const std::string& name) {
  std::vector<std::string> out;
  for (size_t start = 0; start < name.size();) {
    const size_t sp = std::min(name.find(' ', start), name.size());
    if (sp > start) out.push_back(name.substr(start, sp - start));
    start = sp + 1;
  }
  return out;
}

const BatchCommand* commandOf(const std::vector<std::string>& argv, std::size_t* nwords) {
  const BatchCommand* best = nullptr;
  for (const auto& c : batchCommands()) {
    const auto w = words(c.name);
    if (w.size() <= argv.size() && std::equal(w.begin(), w.end(), argv.begin()) && (!best || w.size() > *nwords)) {
      best = &c;
      *nwords = w.size();
    }
  }
  return best;
}

void disableCallbacks(CLI::App* app) {
  app->callback(std::function<void()>());
  for (CLI::App* sub : app->get_subcommands([](CLI::App*) { return true; })) disableCallbacks(sub);
}

int parseWith(CLI::App& app, const std::vector<std::string>& argv) {
  std::vector<std::string> copy{"retex"};
  copy.insert(copy.end(), argv.begin(), argv.end());
  std::vector<char*> args;
  for (auto& a : copy) args.push_back(a.data());
  app.parse(int(args.size()), args.data());
  return 0;
}

}  // namespace

int runCommandInProcess(const std::vector<std::string>& argv) {
  std::size_t n = 0;
  const BatchCommand* c = commandOf(argv, &n);
  if (!c) {
    std::fprintf(stderr, "error: unknown command '%s' (batch)\n", argv.empty() ? "" : argv[0].c_str());
    return 2;
  }
  CLI::App app{"retex", "retex"};
  app.require_subcommand(1);
  c->add(app);
  try {
    parseWith(app, argv);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "error: %s (command line)\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "error: out of host memory (an allocation failed; try a smaller input)\n");
    return 1;
  } catch (const cv::Exception& e) {
    std::fprintf(stderr, "error: internal error in OpenCV's %s: %s\n", e.func.c_str(), sanitized(e.err, 200).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return exitCodeFor(e);
  }
  return 0;
}

std::string checkCommandOptions(const BatchCommand& command, const std::vector<std::string>& argv) {
  CLI::App app{"retex", "retex"};
  app.require_subcommand(1);
  command.add(app);
  disableCallbacks(&app);
  try {
    parseWith(app, argv);
  } catch (const CLI::CallForHelp&) {
    return "--help is not a job option";
  } catch (const CLI::ParseError& e) {
    return e.what();
  }
  return "";
}

}  // namespace retex::app
