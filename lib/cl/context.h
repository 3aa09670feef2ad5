#pragma once
// The OpenCL runtime of one device: context, in-order profiling queue, program
// cache (memory + disk), kernel launch with work sizes from the device, profiling.
//
//   auto ctx = retex::cl::Context::create("auto");          // or --device / RETEX_DEVICE
//   cl::Kernel k = ctx->kernel("imgproc/pyramid", "pyr_down", {{"CH", "3"}});
//   ctx->run(k, {w, h}, src.buffer(), dst.buffer(), w, h);   // sets args, rounds global size up
//
// A Context outlives every Buffer/DeviceImage made from it. Not thread-safe: use one
// Context per thread.
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string_view>
#include <string>
#include <unordered_map>
#include <vector>

#include "cl/device.h"
#include "cl/error.h"
#include "cl/program_cache.h"

namespace retex::cl {

// -D defines of a program variant: name -> value ("" for a bare -DNAME). Sorted, so
// the same set always gives the same build options and cache key.
using Defines = std::map<std::string, std::string>;
std::string buildOptions(const Defines& defines);

class Buffer;
class DeviceImage;

// Global work size of a launch (x, y); y = 1 for 1D kernels.
struct Range {
  std::size_t x = 1, y = 1;
};

// Per-kernel event times (RETEX_PROFILE=1 prints them to stderr when the Context dies).
class Profiler {
 public:
  bool enabled() const { return enabled_; }
  void setEnabled(bool on) { enabled_ = on; }
  void record(const std::string& kernel, const ::cl::Event& event);
  void collect();  // folds completed events into the totals
  std::string report();
  struct Entry {
    std::size_t calls = 0;
    double total_ms = 0, max_ms = 0;
  };
  const std::map<std::string, Entry>& totals() {
    collect();
    return totals_;
  }

 private:
  bool enabled_ = false;
  std::vector<std::pair<std::string, ::cl::Event>> pending_;
  std::map<std::string, Entry> totals_;
};

// Milliseconds between an event's start and end (profiling must be on: it always is).
double eventMs(const ::cl::Event& event);

struct ProgramCacheStats {
  std::size_t memory_hits = 0, disk_hits = 0, builds = 0, disk_rejected = 0;
};

class Context {
 public:
  // Selects a device by `spec` (empty = $RETEX_DEVICE or auto); `source` names the
  // flag for error messages. Throws InvalidInput when nothing matches, NoDeviceError
  // when there is no device at all.
  static std::shared_ptr<Context> create(const std::string& spec = {}, const std::string& source = {});
  explicit Context(const DeviceInfo& device);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const DeviceInfo& info() const { return info_; }
  ::cl::Context& context() { return context_; }
  ::cl::CommandQueue& queue() { return queue_; }
  ::cl::Device& device() { return info_.device; }

  // Program of kernels/<file>.cl built with `defines`, cached in memory and on disk.
  ::cl::Program program(const std::string& file, const Defines& defines = {});
  // Builds `source` (already include-resolved) under `name`; same caching as program().
  ::cl::Program programFromSource(const std::string& name, const std::string& source, const std::string& hash,
                                  const Defines& defines = {});
  // A kernel object (cached per program and function name; lives as long as the Context).
  ::cl::Kernel kernel(const std::string& file, const std::string& function, const Defines& defines = {});
  ::cl::Kernel kernel(const ::cl::Program& program, const std::string& function);

  // Work-group size for a 1D/2D launch of `kernel` on this device.
  ::cl::NDRange localSize(const ::cl::Kernel& kernel, Range global) const;
  // Enqueues `kernel` over `global` (rounded up to the local size; kernels bounds-check).
  ::cl::Event launch(::cl::Kernel& kernel, Range global);
  // Sets `args` in order (Buffer, DeviceImage, cl::Buffer, scalars) and launches.
  template <typename... Args>
  ::cl::Event run(::cl::Kernel& kernel, Range global, const Args&... args) {
    cl_uint index = 0;
    (setArg(kernel, index++, args), ...);
    return launch(kernel, global);
  }
  void finish();

  // Device memory checked before it is spent. The limit is the tightest of the device's
  // global memory, RETEX_DEVICE_MEM_LIMIT (bytes, K/M/G; tests inject a small device with
  // it) and, on a CPU device (its buffers are host memory), the host memory still
  // available (core/memory.h). `what_limit` receives what bounds it.
  std::uint64_t memoryLimit(std::string* what_limit = nullptr) const;
  // The largest single allocation: max_alloc, and the memory limit.
  std::uint64_t maxAllocation() const;
  // Bytes held by this Context's live buffers.
  std::uint64_t liveBytes() const { return live_->load(); }
  // Throws OutOfMemory "<what> needs X of device memory; Y available (Z in use, limit L: <what bounds it>) on <device>"
  // naming `subject` when `bytes` more would not fit.
  void checkMemory(std::uint64_t bytes, std::string_view what, const std::string& subject = {}) const;
  const std::shared_ptr<std::atomic<std::uint64_t>>& liveCounter() const { return live_; }

  Profiler& profiler() { return profiler_; }
  const ProgramCacheStats& cacheStats() const { return stats_; }
  DiskProgramCache& diskCache() { return disk_; }
  void setDiskCache(DiskProgramCache cache) { disk_ = std::move(cache); }
  // Drops the in-memory program cache (tests use it to exercise the disk cache).
  void clearMemoryCache();

  void setArg(::cl::Kernel& kernel, cl_uint index, const Buffer& buffer);
  void setArg(::cl::Kernel& kernel, cl_uint index, const DeviceImage& image);
  template <typename T>
  void setArg(::cl::Kernel& kernel, cl_uint index, const T& value) {
    check(kernel.setArg(index, value), "clSetKernelArg");
  }

 private:
  std::string cacheKey(const std::string& hash, const std::string& options) const;

  DeviceInfo info_;
  ::cl::Context context_;
  ::cl::CommandQueue queue_;
  DiskProgramCache disk_;
  std::unordered_map<std::string, ::cl::Program> programs_;  // key -> program
  std::unordered_map<std::string, ::cl::Kernel> kernels_;    // key + function -> kernel
  Profiler profiler_;
  ProgramCacheStats stats_;
  std::shared_ptr<std::atomic<std::uint64_t>> live_ = std::make_shared<std::atomic<std::uint64_t>>(0);
};

}  // namespace retex::cl
