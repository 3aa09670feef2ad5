#include "cl/program_cache.h"

#include <cstdlib>
#include <cstring>

#include "cl/kernel_source.h"
#include "core/fs.h"
#include "core/log.h"

namespace retex::cl {

namespace {
constexpr char kMagic[8] = {'R', 'E', 'T', 'E', 'X', 'C', 'L', '1'};

template <typename T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

template <typename T>
bool get(const std::string& in, size_t& pos, T& v) {
  if (pos + sizeof(T) > in.size()) return false;
  std::memcpy(&v, in.data() + pos, sizeof(T));
  pos += sizeof(T);
  return true;
}
}  // namespace

DiskProgramCache::DiskProgramCache() {
  const char* off = std::getenv("RETEX_CL_CACHE");
  if (off && std::string(off) == "0") return;
  if (const char* d = std::getenv("RETEX_CL_CACHE_DIR"); d && *d) {
    dir_ = d;
  } else if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) {
    dir_ = std::filesystem::path(x) / "retex" / "cl";
  } else if (const char* h = std::getenv("HOME"); h && *h) {
    dir_ = std::filesystem::path(h) / ".cache" / "retex" / "cl";
  }
}

DiskProgramCache::DiskProgramCache(std::filesystem::path dir) : dir_(std::move(dir)) {}

std::filesystem::path DiskProgramCache::pathFor(const std::string& key) const {
  return dir_ / (contentHash(key) + ".bin");
}

std::optional<std::vector<unsigned char>> DiskProgramCache::load(const std::string& key) const {
  if (!enabled()) return std::nullopt;
  auto path = pathFor(key);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  std::string data;
  try {
    data = readFile(path);
  } catch (const std::exception& e) {
    log().warn("program cache: cannot read {}: {}", path.string(), e.what());
    return std::nullopt;
  }
  size_t pos = 0;
  std::uint32_t key_len = 0;
  std::uint64_t bin_len = 0, bin_hash = 0;
  bool ok = data.size() >= sizeof(kMagic) && std::memcmp(data.data(), kMagic, sizeof(kMagic)) == 0;
  pos = sizeof(kMagic);
  ok = ok && get(data, pos, key_len) && pos + key_len <= data.size() && data.compare(pos, key_len, key) == 0;
  pos += key_len;
  ok = ok && get(data, pos, bin_len) && get(data, pos, bin_hash) && bin_len > 0 && pos + bin_len == data.size() &&
       fnv1a64(std::string_view(data.data() + pos, bin_len)) == bin_hash;
  if (!ok) {
    log().warn("program cache: discarding corrupt or mismatched entry {}", path.string());
    remove(key);
    return std::nullopt;
  }
  return std::vector<unsigned char>(data.begin() + static_cast<std::ptrdiff_t>(pos), data.end());
}

void DiskProgramCache::store(const std::string& key, const std::vector<unsigned char>& binary) const {
  if (!enabled() || binary.empty()) return;
  std::string out(kMagic, sizeof(kMagic));
  put(out, static_cast<std::uint32_t>(key.size()));
  out += key;
  put(out, static_cast<std::uint64_t>(binary.size()));
  std::string_view bin(reinterpret_cast<const char*>(binary.data()), binary.size());
  put(out, fnv1a64(bin));
  out.append(bin);
  try {
    writeFileAtomic(pathFor(key), out);
  } catch (const std::exception& e) {
    log().warn("program cache: cannot store {}: {}", pathFor(key).string(), e.what());
  }
}

void DiskProgramCache::remove(const std::string& key) const {
  std::error_code ec;
  std::filesystem::remove(pathFor(key), ec);
}

}  // namespace retex::cl
