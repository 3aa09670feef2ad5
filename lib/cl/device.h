#pragma once
// Device discovery and the --device / RETEX_DEVICE selection rules:
//   auto            a GPU if there is one, else a CPU, else the first device
//   cpu | gpu       the first device of that type
//   P:D             platform P, device D (indices as `retex devices` prints them)
//   <substring>     first device whose device or platform name contains it (case-insensitive)
#include <cstdint>
#include <string>
#include <vector>

#include "cl/opencl.h"

namespace retex::cl {

struct DeviceInfo {
  int platform_index = 0;        // P in "P:D"
  int device_index = 0;          // D in "P:D"
  std::string platform_name;     // CL_PLATFORM_NAME
  std::string platform_version;  // CL_PLATFORM_VERSION
  std::string name;              // CL_DEVICE_NAME
  std::string vendor;            // CL_DEVICE_VENDOR
  std::string type;              // "GPU", "CPU", "ACCELERATOR" or "OTHER"
  std::string driver_version;    // CL_DRIVER_VERSION
  std::string device_version;    // CL_DEVICE_VERSION
  std::string opencl_c_version;  // CL_DEVICE_OPENCL_C_VERSION
  unsigned compute_units = 0;    // CL_DEVICE_MAX_COMPUTE_UNITS
  std::uint64_t global_mem = 0;  // bytes
  std::uint64_t max_alloc = 0;   // CL_DEVICE_MAX_MEM_ALLOC_SIZE, bytes
  std::uint64_t local_mem = 0;   // bytes
  std::size_t max_work_group = 0;
  ::cl::Device device;           // the handle

  std::string id() const { return std::to_string(platform_index) + ":" + std::to_string(device_index); }
  // "0:0 pthread-skylake [CPU, Portable Computing Language]"
  std::string label() const;
};

// Every device of every platform. Throws NoDeviceError when the ICD loader finds no
// platform or no device (with a hint to install pocl-opencl-icd).
std::vector<DeviceInfo> listDevices();

// Applies the selection rules to `devices`. Throws retex::InvalidInput (exit 2) naming
// `source` ("--device" or "RETEX_DEVICE") and listing the available devices when nothing matches.
const DeviceInfo& selectDevice(const std::vector<DeviceInfo>& devices, const std::string& spec,
                               const std::string& source = "--device");

// The spec to use when the caller gives none: $RETEX_DEVICE, else "auto".
// `source` receives "RETEX_DEVICE" or "default".
std::string defaultDeviceSpec(std::string* source = nullptr);

}  // namespace retex::cl
