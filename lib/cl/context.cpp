#include "cl/context.h"

#include <algorithm>
#include <cstdio>
#include <cstdint>
#include <cstdlib>

#include "cl/buffer.h"
#include "cl/device_image.h"
#include "cl/kernels.h"
#include "core/log.h"
#include "core/memory.h"

namespace retex::cl {

std::string buildOptions(const Defines& defines) {
  std::string opts = "-cl-std=CL1.2";
  for (const auto& [name, value] : defines) {
    opts += " -D" + name;
    if (!value.empty()) opts += "=" + value;
  }
  return opts;
}

double eventMs(const ::cl::Event& event) {
  cl_ulong start = 0, end = 0;
  check(event.wait(), "clWaitForEvents");
  check(event.getProfilingInfo(CL_PROFILING_COMMAND_START, &start), "clGetEventProfilingInfo");
  check(event.getProfilingInfo(CL_PROFILING_COMMAND_END, &end), "clGetEventProfilingInfo");
  return end > start ? static_cast<double>(end - start) * 1e-6 : 0.0;
}

void Profiler::record(const std::string& kernel, const ::cl::Event& event) {
  if (!enabled_) return;
  pending_.emplace_back(kernel, event);
  if (pending_.size() >= 4096) collect();
}

void Profiler::collect() {
  for (auto& [name, ev] : pending_) {
    double ms = eventMs(ev);
    auto& e = totals_[name];
    e.calls++;
    e.total_ms += ms;
    e.max_ms = std::max(e.max_ms, ms);
  }
  pending_.clear();
}

std::string Profiler::report() {
  collect();
  std::string out = "retex profile (device time per kernel):\n";
  out += fmt::format("  {:<32} {:>8} {:>12} {:>10} {:>10}\n", "kernel", "calls", "total ms", "mean ms", "max ms");
  for (const auto& [name, e] : totals_)
    out += fmt::format("  {:<32} {:>8} {:>12.3f} {:>10.3f} {:>10.3f}\n", name, e.calls, e.total_ms,
                       e.total_ms / static_cast<double>(e.calls), e.max_ms);
  return out;
}

std::shared_ptr<Context> Context::create(const std::string& spec, const std::string& source) {
  std::string src = source;
  std::string s = spec;
  if (s.empty()) s = defaultDeviceSpec(&src);
  if (src.empty() || src == "default") src = "--device";
  auto devices = listDevices();
  return std::make_shared<Context>(selectDevice(devices, s, src));
}

Context::Context(const DeviceInfo& device) : info_(device) {
  cl_int err = CL_SUCCESS;
  context_ = ::cl::Context(info_.device, nullptr, nullptr, nullptr, &err);
  check(err, "clCreateContext");
  queue_ = ::cl::CommandQueue(context_, info_.device, CL_QUEUE_PROFILING_ENABLE, &err);
  check(err, "clCreateCommandQueue");
  const char* prof = std::getenv("RETEX_PROFILE");
  profiler_.setEnabled(prof && std::string(prof) != "0" && *prof);
}

Context::~Context() {
  try {
    queue_.finish();
    if (profiler_.enabled()) std::fputs(profiler_.report().c_str(), stderr);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[retex] warning: %s\n", e.what());
  }
}

std::string Context::cacheKey(const std::string& hash, const std::string& options) const {
  return info_.platform_name + "|" + info_.platform_version + "|" + info_.name + "|" + info_.vendor + "|" +
         info_.driver_version + "|" + info_.device_version + "|" + hash + "|" + options;
}

::cl::Program Context::program(const std::string& file, const Defines& defines) {
  // Embedded kernels never change within a process: the name + options is a complete key.
  // With RETEX_KERNEL_DIR the source is re-read each call and keyed by its hash, so an edited
  // file gives a new program and an unchanged one is a memory hit.
  const bool from_dir = std::getenv("RETEX_KERNEL_DIR") != nullptr;
  std::string mem_key = file + "#" + buildOptions(defines);
  if (!from_dir) {
    if (auto it = programs_.find(mem_key); it != programs_.end()) {
      stats_.memory_hits++;
      return it->second;
    }
  }
  KernelSource ks = kernelSource(file);
  auto prog = programFromSource(file, ks.source, ks.hash, defines);
  if (!from_dir) programs_[mem_key] = prog;
  return prog;
}

::cl::Program Context::programFromSource(const std::string& name, const std::string& source,
                                         const std::string& hash, const Defines& defines) {
  const std::string options = buildOptions(defines);
  const std::string key = cacheKey(hash, options);
  if (auto it = programs_.find(key); it != programs_.end()) {
    stats_.memory_hits++;
    return it->second;
  }
  cl_int err = CL_SUCCESS;
  // 1. The disk cache: a binary the driver accepts and builds.
  if (auto binary = disk_.load(key)) {
    ::cl::Program::Binaries bins{*binary};
    std::vector<cl_int> status;
    ::cl::Program prog(context_, {info_.device}, bins, &status, &err);
    if (err == CL_SUCCESS && prog.build({info_.device}, options.c_str()) == CL_SUCCESS) {
      stats_.disk_hits++;
      programs_[key] = prog;
      return prog;
    }
    log().warn("program cache: driver rejected cached binary for '{}' ({}); rebuilding", name, errorName(err));
    stats_.disk_rejected++;
    disk_.remove(key);
  }
  // 2. Build from source.
  ::cl::Program prog(context_, source, false, &err);
  check(err, "clCreateProgramWithSource");
  cl_int build = prog.build({info_.device}, options.c_str());
  if (build != CL_SUCCESS) {
    std::string log_text;
    prog.getBuildInfo(info_.device, CL_PROGRAM_BUILD_LOG, &log_text);
    if (build == CL_BUILD_PROGRAM_FAILURE || build == CL_INVALID_BUILD_OPTIONS) throw BuildError(name, options, log_text);
    check(build, "clBuildProgram");
  }
  stats_.builds++;
  programs_[key] = prog;
  // The compiler's messages of a successful build go to the debug log (RETEX_LOG=debug),
  // never to stderr; a failed build carries them in its BuildError.
  {
    std::string log_text;
    if (prog.getBuildInfo(info_.device, CL_PROGRAM_BUILD_LOG, &log_text) == CL_SUCCESS &&
        log_text.find_first_not_of(" \t\r\n") != std::string::npos)
      log().debug("build log of kernels/{}.cl ({}):\n{}", name, options, log_text);
  }
  // 3. Store the binary for the next process.
  if (disk_.enabled()) {
    std::vector<std::vector<unsigned char>> bins;
    if (prog.getInfo(CL_PROGRAM_BINARIES, &bins) == CL_SUCCESS && bins.size() == 1) disk_.store(key, bins[0]);
  }
  return prog;
}

::cl::Kernel Context::kernel(const std::string& file, const std::string& function, const Defines& defines) {
  ::cl::Program prog = program(file, defines);
  try {
    return kernel(prog, function);
  } catch (const ClError& e) {
    if (e.code() == CL_INVALID_KERNEL_NAME)
      throw Error("kernel function '" + function + "' not found in kernels/" + file + ".cl");
    throw;
  }
}

::cl::Kernel Context::kernel(const ::cl::Program& prog, const std::string& function) {
  // Kernel objects live as long as the Context (keyed by program object and function):
  // creating them is not free, and releasing a kernel right after its launch races with
  // PoCL 3.1's worker threads.
  std::string key = std::to_string(reinterpret_cast<std::uintptr_t>(prog())) + "#" + function;
  if (auto it = kernels_.find(key); it != kernels_.end()) return it->second;
  cl_int err = CL_SUCCESS;
  ::cl::Kernel k(prog, function.c_str(), &err);
  check(err, "clCreateKernel");
  kernels_[key] = k;
  return k;
}

void Context::clearMemoryCache() {
  programs_.clear();
  kernels_.clear();
}

::cl::NDRange Context::localSize(const ::cl::Kernel& kernel, Range global) const {
  size_t max_wg = 0;
  check(kernel.getWorkGroupInfo(info_.device, CL_KERNEL_WORK_GROUP_SIZE, &max_wg), "clGetKernelWorkGroupInfo");
  max_wg = std::max<size_t>(1, std::min(max_wg, info_.max_work_group));
  if (global.y <= 1) return ::cl::NDRange(std::min<size_t>(max_wg, 256));
  size_t lx = 16, ly = 16;
  while (lx * ly > max_wg) (ly > 1 ? ly : lx) /= 2;
  return ::cl::NDRange(lx, ly);
}

static size_t roundUp(size_t v, size_t m) { return (v + m - 1) / m * m; }

::cl::Event Context::launch(::cl::Kernel& kernel, Range global) {
  RETEX_CHECK(global.x > 0 && global.y > 0, "kernel launch with an empty range {}x{}", global.x, global.y);
  ::cl::NDRange local = localSize(kernel, global);
  ::cl::NDRange g = global.y <= 1 ? ::cl::NDRange(roundUp(global.x, local[0]))
                                  : ::cl::NDRange(roundUp(global.x, local[0]), roundUp(global.y, local[1]));
  ::cl::Event ev;
  const cl_int err = queue_.enqueueNDRangeKernel(kernel, ::cl::NullRange, g, local, nullptr, &ev);
  if (err != CL_SUCCESS || faultArmed("clEnqueueNDRangeKernel")) {
    std::string fname;
    kernel.getInfo(CL_KERNEL_FUNCTION_NAME, &fname);
    while (!fname.empty() && fname.back() == '\0') fname.pop_back();
    check(err, ("clEnqueueNDRangeKernel(" + fname + ")").c_str());
  }
  if (profiler_.enabled()) {
    std::string fname;
    kernel.getInfo(CL_KERNEL_FUNCTION_NAME, &fname);
    while (!fname.empty() && fname.back() == '\0') fname.pop_back();
    profiler_.record(fname, ev);
  }
  return ev;
}

std::uint64_t Context::memoryLimit(std::string* what_limit) const {
  std::uint64_t limit = info_.global_mem;
  std::string what = "the device's global memory";
  if (const char* env = std::getenv("RETEX_DEVICE_MEM_LIMIT"); env && *env) {
    if (auto v = parseByteSize(env); v && *v < limit) {
      limit = *v;
      what = "RETEX_DEVICE_MEM_LIMIT";
    }
  }
  if (info_.type == "CPU") {
    const HostMemory host = availableHostMemory();
    const std::uint64_t host_limit = host.available + liveBytes();  // live buffers are already host memory
    if (host_limit < limit) {
      limit = host_limit;
      what = "host memory of the CPU device: " + host.limit;
    }
  }
  if (what_limit) *what_limit = what;
  return limit;
}

std::uint64_t Context::maxAllocation() const { return std::min<std::uint64_t>(info_.max_alloc, memoryLimit()); }

void Context::checkMemory(std::uint64_t bytes, std::string_view what, const std::string& subject) const {
  std::string bound;
  const std::uint64_t limit = memoryLimit(&bound), live = liveBytes();
  if (live + bytes > limit)
    throw OutOfMemory(fmt::format("{} needs {} of device memory; {} available ({} in use, limit {}: {}) on {}", what,
                                  formatBytes(bytes), formatBytes(limit > live ? limit - live : 0), formatBytes(live),
                                  formatBytes(limit), bound, info_.name),
                      subject);
}

void Context::finish() { check(queue_.finish(), "clFinish"); }

void Context::setArg(::cl::Kernel& kernel, cl_uint index, const Buffer& buffer) {
  check(kernel.setArg(index, buffer.get()), "clSetKernelArg");
}

void Context::setArg(::cl::Kernel& kernel, cl_uint index, const DeviceImage& image) {
  setArg(kernel, index, image.buffer());
}

}  // namespace retex::cl
