#include "core/memory.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include <sys/resource.h>
#include <unistd.h>

#include <fmt/format.h>

#include "core/error.h"

namespace retex {

namespace {

constexpr std::uint64_t kUnlimited = std::numeric_limits<std::uint64_t>::max();

std::uint64_t readFirstNumber(const char* path) {
  std::ifstream in(path);
  std::string s;
  if (!(in >> s) || s == "max") return kUnlimited;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  return end && *end == 0 ? v : kUnlimited;
}

// Field `key` of /proc/meminfo or /proc/self/status in bytes ("MemAvailable:  123 kB").
std::uint64_t procField(const char* path, std::string_view key) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.compare(0, key.size(), key) != 0 || line.size() <= key.size() || line[key.size()] != ':') continue;
    std::istringstream f(line.substr(key.size() + 1));
    unsigned long long v = 0;
    std::string unit;
    if (!(f >> v)) return kUnlimited;
    f >> unit;
    return unit == "kB" ? v * 1024ull : v;
  }
  return kUnlimited;
}

}  // namespace

std::optional<std::uint64_t> parseByteSize(std::string_view text) {
  if (text.empty()) return std::nullopt;
  std::uint64_t mult = 1;
  switch (text.back()) {
    case 'K': case 'k': mult = 1ull << 10; break;
    case 'M': case 'm': mult = 1ull << 20; break;
    case 'G': case 'g': mult = 1ull << 30; break;
    default: break;
  }
  if (mult != 1) text.remove_suffix(1);
  if (text.empty() || text.size() > 15 || text.find_first_not_of("0123456789") != std::string_view::npos)
    return std::nullopt;
  return std::stoull(std::string(text)) * mult;
}

std::string formatBytes(std::uint64_t bytes) {
  if (bytes >= (1ull << 30)) return fmt::format("{:.2f} GiB", double(bytes) / double(1ull << 30));
  if (bytes < (1ull << 20)) return fmt::format("{:.1f} KiB", double(bytes) / 1024.0);
  return fmt::format("{:.1f} MiB", double(bytes) / double(1ull << 20));
}

HostMemory availableHostMemory() {
  HostMemory best{kUnlimited, "unlimited"};
  auto consider = [&](std::uint64_t v, const char* what) {
    if (v < best.available) best = {v, what};
  };
  consider(procField("/proc/meminfo", "MemAvailable"), "MemAvailable");
  rlimit rl{};
  if (::getrlimit(RLIMIT_AS, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
    const std::uint64_t used = procField("/proc/self/status", "VmSize");
    const std::uint64_t lim = rl.rlim_cur;
    consider(used == kUnlimited ? lim : (lim > used ? lim - used : 0), "ulimit -v");
  }
  if (::getrlimit(RLIMIT_DATA, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
    const std::uint64_t used = procField("/proc/self/status", "VmData");
    const std::uint64_t lim = rl.rlim_cur;
    consider(used == kUnlimited ? lim : (lim > used ? lim - used : 0), "ulimit -d");
  }
  const std::uint64_t cg_max = readFirstNumber("/sys/fs/cgroup/memory.max");
  if (cg_max != kUnlimited) {
    const std::uint64_t cur = readFirstNumber("/sys/fs/cgroup/memory.current");
    consider(cur == kUnlimited ? cg_max : (cg_max > cur ? cg_max - cur : 0), "cgroup memory.max");
  }
  if (const char* env = std::getenv("RETEX_HOST_MEM_LIMIT"); env && *env)
    if (auto v = parseByteSize(env)) consider(*v, "RETEX_HOST_MEM_LIMIT");
  return best;
}

void checkHostMemory(std::uint64_t bytes, std::string_view what, const std::string& subject) {
  const HostMemory m = availableHostMemory();
  if (bytes > m.available)
    throw OutOfMemory(fmt::format("{} needs {} of host memory; {} available ({})", what, formatBytes(bytes),
                                  formatBytes(m.available), m.limit),
                      subject);
}

}  // namespace retex
