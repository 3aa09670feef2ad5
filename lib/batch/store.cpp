#include "batch/store.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>

#include <fmt/format.h>

#include "core/error.h"
#include "core/fs.h"

namespace retex::batch {

namespace {
constexpr std::uint32_t kK[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5, 0xd807aa98, 0x12835b01,
    0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc,
    0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147,
    0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116, 0x1e376c08,
    0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3, 0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208,
    0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};
inline std::uint32_t rotr(std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }
}  // namespace

Sha256::Sha256()
    : h_{0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19} {}

void Sha256::block(const std::uint8_t* p) {
  std::uint32_t w[64];
  for (int i = 0; i < 16; ++i)
    w[i] = std::uint32_t(p[4 * i]) << 24 | std::uint32_t(p[4 * i + 1]) << 16 | std::uint32_t(p[4 * i + 2]) << 8 | p[4 * i + 3];
  for (int i = 16; i < 64; ++i) {
    const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  std::uint32_t a = h_[0], b = h_[1], c = h_[2], d = h_[3], e = h_[4], f = h_[5], g = h_[6], h = h_[7];
  for (int i = 0; i < 64; ++i) {
    const std::uint32_t t1 = h + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + kK[i] + w[i];
    const std::uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
    h = g; g = f; f = e; e = d + t1; d = c; c = b; b = a; a = t1 + t2;
  }
  h_[0] += a; h_[1] += b; h_[2] += c; h_[3] += d; h_[4] += e; h_[5] += f; h_[6] += g; h_[7] += h;
}

void Sha256::update(const void* data, std::size_t size) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  bits_ += std::uint64_t(size) * 8;
  while (size > 0) {
    const std::size_t n = std::min(size, sizeof(buf_) - used_);
    std::memcpy(buf_ + used_, p, n);
    used_ += n; p += n; size -= n;
    if (used_ == 64) {
      block(buf_);
      used_ = 0;
    }
  }
}

std::string Sha256::hexDigest() {
  const std::uint64_t bits = bits_;
  const std::uint8_t pad = 0x80, zero = 0;
  update(&pad, 1);
  while (used_ != 56) update(&zero, 1);
  std::uint8_t len[8];
  for (int i = 0; i < 8; ++i) len[i] = std::uint8_t(bits >> (56 - 8 * i));
  update(len, 8);
  std::string out;
  for (std::uint32_t v : h_) out += fmt::format("{:08x}", v);
  return out;
}

JobPaths jobPaths(const fs::path& out_dir, const std::string& name) {
  JobPaths p;
  p.dir = out_dir / "jobs" / name;
  p.log = p.dir / "log.txt";
  p.stdout_ = p.dir / ".stdout.json";
  p.summary = p.dir / "summary.json";
  p.done = p.dir / "done.json";
  p.failed = p.dir / "failed.json";
  p.lock = p.dir / "job.lock";
  p.thumb = p.dir / "thumb.png";
  return p;
}

namespace {

void hashFileContents(Sha256& sha, const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InvalidInput(fmt::format("cannot read input '{}'", file.string()), "batch");
  char buf[1 << 16];
  std::uint64_t n = 0;
  while (in) {
    in.read(buf, sizeof buf);
    sha.update(buf, std::size_t(in.gcount()));
    n += std::uint64_t(in.gcount());
  }
  sha.update(fmt::format("|{}|", n));
}

bool skippedName(const std::string& name) {
  return name.empty() || name[0] == '.' || name == "job.lock";
}

}  // namespace

std::string hashJob(const std::string& command, const std::vector<std::string>& hashed_argv,
                    const std::vector<std::string>& inputs) {
  Sha256 sha;
  sha.update("retex-batch-job-v1\n" + command + "\n");
  for (const auto& a : hashed_argv) sha.update(fmt::format("{}:{}\n", a.size(), a));
  for (const auto& input : inputs) {
    const fs::path p(input);
    std::error_code ec;
    sha.update("input " + input + "\n");
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> files;
      for (fs::recursive_directory_iterator it(p, ec), end; !ec && it != end; it.increment(ec)) {
        if (skippedName(it->path().filename().string())) {
          if (it->is_directory()) it.disable_recursion_pending();
          continue;
        }
        if (it->is_regular_file()) files.push_back(it->path());
      }
      std::sort(files.begin(), files.end());
      for (const auto& f : files) {
        sha.update("file " + fs::relative(f, p).generic_string() + "\n");
        hashFileContents(sha, f);
      }
    } else if (fs::is_regular_file(p, ec)) {
      hashFileContents(sha, p);
    } else {
      throw InvalidInput(fmt::format("input '{}' does not exist", input), "batch");
    }
  }
  return sha.hexDigest();
}

std::optional<nlohmann::json> readMarker(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  try {
    nlohmann::json j = nlohmann::json::parse(readFile(path));
    if (!j.is_object() || !j.contains("hash") || !j["hash"].is_string()) return std::nullopt;
    return j;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::string hostName() {
  char buf[256] = {0};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "localhost";
  return buf;
}

std::string JobLock::holder(const fs::path& lock_file, bool* alive) {
  if (alive) *alive = false;
  std::string text;
  try {
    text = readFile(lock_file);
  } catch (const std::exception&) {
    return "";
  }
  std::string host;
  long pid = 0, child = 0;
  try {
    const auto j = nlohmann::json::parse(text);
    host = j.at("host").get<std::string>();
    pid = j.at("pid").get<long>();
    child = j.value("child", 0L);
  } catch (const std::exception&) {
    // A lock being written (created, not yet filled) or torn: treat it as held by a live
    // process on this host unless it is old.
    std::error_code ec;
    const auto age = fs::file_time_type::clock::now() - fs::last_write_time(lock_file, ec);
    if (alive) *alive = !ec && age < std::chrono::seconds(30);
    return "?";
  }
  auto runs = [](long p) { return p > 0 && (::kill(pid_t(p), 0) == 0 || errno == EPERM); };
  if (alive) *alive = host != hostName() || pid <= 0 || runs(pid) || runs(child);
  return child > 0 ? fmt::format("{}:{}+{}", host, pid, child) : fmt::format("{}:{}", host, pid);
}

std::optional<JobLock> JobLock::acquire(const fs::path& lock_file) {
  for (int attempt = 0; attempt < 3; ++attempt) {
    const int fd = ::open(lock_file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd >= 0) {
      const std::string body = nlohmann::json{{"host", hostName()}, {"pid", long(::getpid())}}.dump() + "\n";
      const bool ok = ::write(fd, body.data(), body.size()) == ssize_t(body.size());
      ::close(fd);
      if (!ok) {
        std::error_code ec;
        fs::remove(lock_file, ec);
        throw Error(fmt::format("cannot write the lock '{}'", lock_file.string()));
      }
      return JobLock(lock_file);
    }
    if (errno != EEXIST) throw Error(fmt::format("cannot create the lock '{}': {}", lock_file.string(), std::strerror(errno)));
    bool alive = true;
    const std::string stale = holder(lock_file, &alive);
    if (alive) return std::nullopt;
    // Stale: its process is gone. Take it over by renaming it away first; when what was
    // renamed is not the stale lock (another process took it over in between and made a new
    // one), put that one back and leave the job to it.
    const fs::path aside = temporarySibling(lock_file, "stale");
    std::error_code ec;
    fs::rename(lock_file, aside, ec);
    if (ec) continue;
    if (holder(aside) != stale) {
      const bool restored = ::link(aside.c_str(), lock_file.c_str()) == 0;
      fs::remove(aside, ec);
      if (restored) return std::nullopt;
      continue;
    }
    fs::remove(aside, ec);
  }
  return std::nullopt;
}

JobLock::~JobLock() { release(); }

void JobLock::addChild(long pid) {
  if (path_.empty()) return;
  writeFileAtomic(path_, nlohmann::json{{"host", hostName()}, {"pid", long(::getpid())}, {"child", pid}}.dump() + "\n");
}

void JobLock::release() {
  if (path_.empty()) return;
  std::error_code ec;
  fs::remove(path_, ec);
  path_.clear();
}

std::string fileTail(const fs::path& path, std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff start = size > std::streamoff(max_bytes) ? size - std::streamoff(max_bytes) : 0;
  in.seekg(start);
  std::string s(std::size_t(size - start), '\0');
  in.read(s.data(), std::streamsize(s.size()));
  if (start > 0) {
    const size_t nl = s.find('\n');
    if (nl != std::string::npos && nl + 1 < s.size()) s = s.substr(nl + 1);
  }
  return s;
}

}  // namespace retex::batch
