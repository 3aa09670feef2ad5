#pragma once
// Memory checked before it is spent: the host memory a stage may still allocate, and
// the check every large allocation makes first, so that a request that cannot succeed
// is a clear OutOfMemory naming the size, the estimate and the limit — never an abort
// inside a library that does not check malloc (PoCL, OpenCV).
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace retex {

// The largest image side any command renders or synthesizes, whether the size comes from
// a flag (--size) or a file (a camera JSON).
constexpr int kMaxImageSide = 16384;

struct HostMemory {
  std::uint64_t available = 0;  // bytes this process may still allocate
  std::string limit;            // what bounds it: "MemAvailable", "ulimit -v", "cgroup memory.max", "RETEX_HOST_MEM_LIMIT"
};

// The tightest of: /proc/meminfo MemAvailable; RLIMIT_AS minus the current address space
// (`ulimit -v`); RLIMIT_DATA minus the current data segment; the cgroup v2 memory.max minus
// memory.current; RETEX_HOST_MEM_LIMIT (bytes, K/M/G suffixes; for tests).
HostMemory availableHostMemory();

// Throws OutOfMemory "<what> needs X MiB of host memory; Y MiB available (<limit>)" naming
// `subject` when `bytes` exceeds availableHostMemory().
void checkHostMemory(std::uint64_t bytes, std::string_view what, const std::string& subject = {});

// "1024", "64K", "512M", "2G" (powers of 1024) -> bytes; nullopt when malformed.
std::optional<std::uint64_t> parseByteSize(std::string_view text);

// "40.0 KiB" / "12.3 MiB" / "1.50 GiB".
std::string formatBytes(std::uint64_t bytes);

}  // namespace retex
