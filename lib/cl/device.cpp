#include "cl/device.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <regex>

#include "cl/error.h"

namespace retex::cl {

namespace {

std::string trimNul(std::string s) {
  while (!s.empty() && (s.back() == '\0' || s.back() == ' ')) s.pop_back();
  return s;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string typeName(cl_device_type t) {
  if (t & CL_DEVICE_TYPE_GPU) return "GPU";
  if (t & CL_DEVICE_TYPE_CPU) return "CPU";
  if (t & CL_DEVICE_TYPE_ACCELERATOR) return "ACCELERATOR";
  return "OTHER";
}

template <cl_int Name, typename T>
T info(const ::cl::Device& d) {
  T value{};
  check(d.getInfo(Name, &value), "clGetDeviceInfo");
  return value;
}

}  // namespace

std::string DeviceInfo::label() const {
  return id() + " " + name + " [" + type + ", " + platform_name + "]";
}

std::vector<DeviceInfo> listDevices() {
  std::vector<::cl::Platform> platforms;
  cl_int err = ::cl::Platform::get(&platforms);
  if (err == -1001 /* CL_PLATFORM_NOT_FOUND_KHR */ || platforms.empty())
    throw NoDeviceError(
        "no OpenCL platform found; install an OpenCL driver (apt-get install pocl-opencl-icd for the CPU) "
        "or check OCL_ICD_VENDORS");
  check(err, "clGetPlatformIDs");
  std::vector<DeviceInfo> out;
  for (size_t p = 0; p < platforms.size(); ++p) {
    std::vector<::cl::Device> devices;
    err = platforms[p].getDevices(CL_DEVICE_TYPE_ALL, &devices);
    if (err == CL_DEVICE_NOT_FOUND) continue;
    check(err, "clGetDeviceIDs");
    std::string pname, pversion;
    check(platforms[p].getInfo(CL_PLATFORM_NAME, &pname), "clGetPlatformInfo");
    check(platforms[p].getInfo(CL_PLATFORM_VERSION, &pversion), "clGetPlatformInfo");
    for (size_t d = 0; d < devices.size(); ++d) {
      DeviceInfo di;
      di.platform_index = static_cast<int>(p);
      di.device_index = static_cast<int>(d);
      di.platform_name = trimNul(pname);
      di.platform_version = trimNul(pversion);
      di.device = devices[d];
      di.name = trimNul(info<CL_DEVICE_NAME, std::string>(devices[d]));
      di.vendor = trimNul(info<CL_DEVICE_VENDOR, std::string>(devices[d]));
      di.type = typeName(info<CL_DEVICE_TYPE, cl_device_type>(devices[d]));
      di.driver_version = trimNul(info<CL_DRIVER_VERSION, std::string>(devices[d]));
      di.device_version = trimNul(info<CL_DEVICE_VERSION, std::string>(devices[d]));
      di.opencl_c_version = trimNul(info<CL_DEVICE_OPENCL_C_VERSION, std::string>(devices[d]));
      di.compute_units = info<CL_DEVICE_MAX_COMPUTE_UNITS, cl_uint>(devices[d]);
      di.global_mem = info<CL_DEVICE_GLOBAL_MEM_SIZE, cl_ulong>(devices[d]);
      di.max_alloc = info<CL_DEVICE_MAX_MEM_ALLOC_SIZE, cl_ulong>(devices[d]);
      di.local_mem = info<CL_DEVICE_LOCAL_MEM_SIZE, cl_ulong>(devices[d]);
      di.max_work_group = info<CL_DEVICE_MAX_WORK_GROUP_SIZE, size_t>(devices[d]);
      out.push_back(std::move(di));
    }
  }
  if (out.empty())
    throw NoDeviceError(
        "no OpenCL device found on any platform; install an OpenCL driver (apt-get install pocl-opencl-icd)");
  return out;
}

const DeviceInfo& selectDevice(const std::vector<DeviceInfo>& devices, const std::string& spec_in,
                               const std::string& source) {
  std::string spec = lower(spec_in);
  auto byType = [&](const char* t) -> const DeviceInfo* {
    for (const auto& d : devices)
      if (d.type == t) return &d;
    return nullptr;
  };
  const DeviceInfo* found = nullptr;
  if (spec.empty() || spec == "auto") {
    found = byType("GPU");
    if (!found) found = byType("CPU");
    if (!found && !devices.empty()) found = &devices.front();
  } else if (spec == "cpu") {
    found = byType("CPU");
  } else if (spec == "gpu") {
    found = byType("GPU");
  } else if (std::smatch m; std::regex_match(spec, m, std::regex(R"((\d+):(\d+))"))) {
    int p = std::stoi(m[1]), d = std::stoi(m[2]);
    for (const auto& dev : devices)
      if (dev.platform_index == p && dev.device_index == d) found = &dev;
  } else {
    for (const auto& dev : devices)
      if (lower(dev.name).find(spec) != std::string::npos ||
          lower(dev.platform_name).find(spec) != std::string::npos) {
        found = &dev;
        break;
      }
  }
  if (!found) {
    std::string list;
    for (const auto& d : devices) list += "\n  " + d.label();
    throw InvalidInput("no OpenCL device matches '" + spec_in + "'\navailable devices:" + list +
                           "\n(use auto, cpu, gpu, P:D or a name substring)",
                       source);
  }
  return *found;
}

std::string defaultDeviceSpec(std::string* source) {
  if (const char* env = std::getenv("RETEX_DEVICE"); env && *env) {
    if (source) *source = "RETEX_DEVICE";
    return env;
  }
  if (source) *source = "default";
  return "auto";
}

}  // namespace retex::cl
