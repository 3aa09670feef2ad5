// retex devices: list OpenCL platforms and devices, and which one `auto` picks.
#include <cstdio>
#include <iostream>

#include "cli_common.h"
#include "commands.h"

namespace retex::app {

void addDevicesCommand(CLI::App& app) {
  auto flags = std::make_shared<CommonFlags>();
  CLI::App* cmd = app.add_subcommand("devices", "List OpenCL platforms and devices")
                      ->footer("Example:\n  retex devices\n  retex devices --json\n  RETEX_DEVICE=cpu retex devices");
  addCommonFlags(cmd, *flags);
  cmd->callback([flags] {
    applyCommonFlags(*flags);
    auto devices = cl::listDevices();
    std::string source = "--device";
    std::string spec = flags->device;
    if (spec.empty()) {
      spec = cl::defaultDeviceSpec(&source);
      if (source != "RETEX_DEVICE") source = "--device";
    }
    const cl::DeviceInfo& chosen = cl::selectDevice(devices, spec, source);
    const cl::DeviceInfo& autod = cl::selectDevice(devices, "auto");
    if (flags->json) {
      nlohmann::json j;
      j["devices"] = nlohmann::json::array();
      for (const auto& d : devices) j["devices"].push_back(deviceJson(d));
      j["auto"] = autod.id();
      j["selected"] = chosen.id();
      std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
      return;
    }
    int last_platform = -1;
    for (const auto& d : devices) {
      if (d.platform_index != last_platform) {
        std::printf("platform %d: %s (%s)\n", d.platform_index, d.platform_name.c_str(), d.platform_version.c_str());
        last_platform = d.platform_index;
      }
      std::string marks;
      if (d.id() == autod.id()) marks += " [auto]";
      if (d.id() == chosen.id() && spec != "auto") marks += " [selected]";
      std::printf("  %s  %s%s\n", d.id().c_str(), d.name.c_str(), marks.c_str());
      std::printf("      type %s, %u compute units, %.0f MiB global memory (max alloc %.0f MiB), %.0f KiB local\n",
                  d.type.c_str(), d.compute_units, d.global_mem / 1048576.0, d.max_alloc / 1048576.0,
                  d.local_mem / 1024.0);
      std::printf("      %s, driver %s, %s\n", d.opencl_c_version.c_str(), d.driver_version.c_str(),
                  d.device_version.c_str());
    }
    std::printf("auto picks %s (%s)\n", autod.id().c_str(), autod.name.c_str());
  });
}

}  // namespace retex::app
