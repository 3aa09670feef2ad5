#pragma once
// The commands `retex batch` can run, one table entry each (batch_jobs.cpp): which options
// are input files (hashed by content, resolved against the manifest's folder), which are
// outputs (placed in the job's folder by the batch), and the main render shown in the report.
// A job runs through the same CLI11 parser and callback as the command line.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace retex::app {

// An output option of a command: the batch sets it to a path inside the job's folder.
struct BatchOutput {
  std::string flag;   // e.g. "-o", "--keep-intermediates"
  std::string path;   // its value, relative to the job's folder, e.g. "out" or "output.png"
  bool always;        // set on every job (the main output); otherwise only when the manifest gives it `true`
};

struct BatchCommand {
  std::string name;                  // the command words: "synth", "retexture image"
  void (*add)(CLI::App& app);        // registers the command on a CLI11 app (commands.h)
  std::vector<std::string> inputs;   // options whose values are input files or folders; "--flag:" = values K:file, the file an input
  std::vector<BatchOutput> outputs;  // output options; the first is the main output
  std::string render;                // the main render: "" = the main output itself (an image);
                                     // else relative to the main output, "{--flag.stem}" = the stem of that option's first value
};

// Every command `retex batch` knows.
const std::vector<BatchCommand>& batchCommands();
// The entry named `name`, or nullptr.
const BatchCommand* findBatchCommand(const std::string& name);
// Runs `argv` (command words first, e.g. {"synth", "--exemplar", ...}) through a fresh CLI11 app
// holding that command, as main() would: returns its exit status (errors as "error: ..." on stderr).
int runCommandInProcess(const std::vector<std::string>& argv);
// Parses `argv` for `command` without running it; "" when the options parse, else CLI11's
// message (an unknown option, a missing required one, a value of the wrong type).
std::string checkCommandOptions(const BatchCommand& command, const std::vector<std::string>& argv);

}  // namespace retex::app
