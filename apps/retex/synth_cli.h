#pragma once
// `retex synth`: the command (cmd_synth.cpp) parses the shared flags and dispatches on
// --method; each method family adds its own flags and runs in its own file
// (synth_pixel_cli.cpp for --method pixel).
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cli_common.h"

namespace retex::app {

// What every method gets from the command line.
struct SynthRequest {
  CommonFlags common;             // --device --seed --quiet --json
  std::string exemplar;           // --exemplar: input texture (PNG/JPEG/...)
  std::string output;             // -o: output PNG (written atomically)
  int width = 0, height = 0;      // --size WxH, already checked (1..16384)
  std::string keep_intermediates; // --keep-intermediates DIR ("" = none)
};

// Flags of --method pixel (Wei-Levoy family, issue 4). Owned by synth_pixel_cli.cpp.
struct PixelSynthFlags {
  int levels = 3;                  // --levels: pyramid levels
  int neighborhood = 5;            // --neighborhood: fine-level neighbourhood side (odd)
  std::string exemplar_control;    // --exemplar-control: control map of the exemplar (EXR/PNG)
  std::string target_control;      // --target-control: control map of the output (EXR/PNG)
  std::string orientation;         // --orientation: orientation field of the output (EXR)
  std::string extra;               // free for the implementation (e.g. neighbourhood shape)
  std::string shape = "square";    // --shape: fine-level neighbourhood shape: square | lshaped | rect5x3
  int passes = 2;                  // --passes: correction passes per finer level
  int coherence_k = 4;             // --coherence-k: k-coherence set size
  int control_bins = 32;           // --control-bins: bins of the control value
  bool sequential = false;         // --sequential: exact sequential Wei-Levoy (small sizes only)
};

// Registers the --method pixel flags on the `synth` subcommand.
void addPixelSynthOptions(CLI::App& synth, PixelSynthFlags& flags);
// Runs pixel synthesis: reads inputs (InvalidInput naming the file/flag on bad input),
// sets `output` (the caller writes it, after its "synthesize" stage: an interruption point)
// and the per-level PNGs under keep_intermediates, and returns the method's summary fields
// (merged into the command's summary / --json output).
nlohmann::json runPixelSynth(cl::Context& ctx, const SynthRequest& req, const PixelSynthFlags& flags, cv::Mat& output);

}  // namespace retex::app
