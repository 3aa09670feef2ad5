#pragma once
// One function per command; main.cpp calls each to register it.
#include <CLI/CLI.hpp>

namespace retex::app {

void addDevicesCommand(CLI::App& app);
void addDemoCommand(CLI::App& app);
void addInfoCommand(CLI::App& app);
void addConvertCommand(CLI::App& app);
void addRenderCommand(CLI::App& app);
void addInpaintCommand(CLI::App& app);
void addUvCommand(CLI::App& app);
void addSynthCommand(CLI::App& app);
void addRetextureCommand(CLI::App& app);
// `retex retexture video`, added to the retexture group by addRetextureCommand.
void addRetextureVideoCommand(CLI::App& group);
void addTransferCommand(CLI::App& app);
void addPropagateCommand(CLI::App& app);
void addFlowCommand(CLI::App& app);
void addTrackCommand(CLI::App& app);
void addVolumeCommand(CLI::App& app);
void addBatchCommand(CLI::App& app);  // also the hidden batch-worker
void addColorizeCommand(CLI::App& app);
void addInsertCommand(CLI::App& app);

}  // namespace retex::app
