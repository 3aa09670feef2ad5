#include <cstring>
#include <fstream>

#include "cl/buffer.h"
#include "cl/kernel_source.h"
#include "core/fs.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {
// A unique kernel source per call, so every test starts from a cold cache entry.
std::string uniqueSource(const std::string& tag) {
  static int n = 0;
  return "// " + tag + " " + std::to_string(::getpid()) + " " + std::to_string(n++) +
         "\n__kernel void add_k(__global float* a, float k, int n) { int i = get_global_id(0); if (i < n) a[i] += k * "
         "SCALE; }\n";
}

// Builds and runs the program; returns a[0] after adding 1*SCALE to zeros.
float runAdd(cl::Context& ctx, const std::string& src) {
  auto prog = ctx.programFromSource("test/add", src, cl::contentHash(src), {{"SCALE", "2.0f"}});
  auto k = ctx.kernel(prog, "add_k");
  cl::Buffer buf(ctx, 4 * sizeof(float));
  buf.fillZero();
  ctx.run(k, {4, 1}, buf, 1.0f, 4);
  float out[4];
  buf.read(out, sizeof(out));
  return out[3];
}

struct CacheFixture {
  cl::Context& ctx = testContext();
  std::filesystem::path dir = freshTempDir("clcache");
  CacheFixture() { ctx.setDiskCache(cl::DiskProgramCache(dir)); }
  ~CacheFixture() { ctx.setDiskCache(cl::DiskProgramCache()); }
  std::filesystem::path onlyEntry() {
    std::vector<std::filesystem::path> files;
    for (auto& e : std::filesystem::directory_iterator(dir)) files.push_back(e.path());
    REQUIRE(files.size() == 1);
    return files[0];
  }
};
}  // namespace

TEST_CASE("program cache: memory hit, then disk hit in a fresh memory cache", "[cl][kernel]") {
  CacheFixture f;
  std::string src = uniqueSource("hit");
  auto before = f.ctx.cacheStats();
  CHECK(runAdd(f.ctx, src) == 2.0f);
  CHECK(f.ctx.cacheStats().builds == before.builds + 1);
  CHECK(runAdd(f.ctx, src) == 2.0f);
  CHECK(f.ctx.cacheStats().memory_hits == before.memory_hits + 1);
  auto entry = f.onlyEntry();
  CHECK(entry.extension() == ".bin");
  f.ctx.clearMemoryCache();
  CHECK(runAdd(f.ctx, src) == 2.0f);
  CHECK(f.ctx.cacheStats().disk_hits == before.disk_hits + 1);
  CHECK(f.ctx.cacheStats().builds == before.builds + 1);
}

TEST_CASE("program cache: different defines are different entries", "[cl][kernel]") {
  CacheFixture f;
  std::string src = uniqueSource("defines");
  f.ctx.programFromSource("test/add", src, cl::contentHash(src), {{"SCALE", "1.0f"}});
  f.ctx.programFromSource("test/add", src, cl::contentHash(src), {{"SCALE", "3.0f"}});
  int files = 0;
  for (auto& e : std::filesystem::directory_iterator(f.dir)) files += e.is_regular_file();
  CHECK(files == 2);
}

TEST_CASE("program cache: corrupt, truncated and foreign entries are detected and rebuilt", "[cl][kernel]") {
  CacheFixture f;
  std::string src = uniqueSource("corrupt");
  REQUIRE(runAdd(f.ctx, src) == 2.0f);
  auto entry = f.onlyEntry();
  std::string good = readFile(entry);
  auto corruptions = std::vector<std::pair<std::string, std::string>>{
      {"empty", ""},
      {"truncated", good.substr(0, good.size() / 2)},
      {"garbage", std::string(200, 'x')},
      {"flipped byte", good.substr(0, good.size() - 10) + "0123456789"},
      {"wrong magic", "XXXXXXXX" + good.substr(8)}};
  for (auto& [what, bytes] : corruptions) {
    CAPTURE(what);
    { std::ofstream(entry, std::ios::binary | std::ios::trunc) << bytes; }
    f.ctx.clearMemoryCache();
    auto before = f.ctx.cacheStats();
    CHECK(runAdd(f.ctx, src) == 2.0f);
    CHECK(f.ctx.cacheStats().builds == before.builds + 1);   // rebuilt from source
    CHECK(f.ctx.cacheStats().disk_hits == before.disk_hits);
    CHECK(readFile(f.onlyEntry()).size() == good.size());      // and re-stored whole
  }
}

TEST_CASE("program cache: a well-formed entry whose binary the driver rejects is rebuilt", "[cl][kernel]") {
  CacheFixture f;
  std::string src = uniqueSource("reject");
  REQUIRE(runAdd(f.ctx, src) == 2.0f);
  auto entry = f.onlyEntry();
  std::string good = readFile(entry);
  // Same header and key, binary replaced by junk with a matching checksum.
  size_t key_len = 0;
  std::memcpy(&key_len, good.data() + 8, 4);
  size_t header = 8 + 4 + key_len;
  std::string junk(256, '\x5a');
  std::string bytes = good.substr(0, header);
  std::uint64_t len = junk.size(), hash = cl::fnv1a64(junk);
  bytes.append(reinterpret_cast<const char*>(&len), 8).append(reinterpret_cast<const char*>(&hash), 8).append(junk);
  { std::ofstream(entry, std::ios::binary | std::ios::trunc) << bytes; }
  f.ctx.clearMemoryCache();
  auto before = f.ctx.cacheStats();
  CHECK(runAdd(f.ctx, src) == 2.0f);
  CHECK(f.ctx.cacheStats().disk_rejected == before.disk_rejected + 1);
  CHECK(f.ctx.cacheStats().builds == before.builds + 1);
}

TEST_CASE("RETEX_CL_CACHE=0 disables the disk cache", "[cl]") {
  ::setenv("RETEX_CL_CACHE", "0", 1);
  cl::DiskProgramCache off;
  ::unsetenv("RETEX_CL_CACHE");
  CHECK_FALSE(off.enabled());
  CHECK_FALSE(off.load("anything").has_value());
  ::setenv("RETEX_CL_CACHE_DIR", "/tmp/retex-cache-dir-test", 1);
  cl::DiskProgramCache custom;
  ::unsetenv("RETEX_CL_CACHE_DIR");
  CHECK(custom.directory() == "/tmp/retex-cache-dir-test");
}

TEST_CASE("a kernel that fails to build raises BuildError with the log and defines", "[cl][kernel]") {
  auto& ctx = testContext();
  std::string bad = "__kernel void broken(__global float* a) { a[0] = undefined_symbol_q + ; }\n";
  try {
    ctx.programFromSource("test/broken", bad, cl::contentHash(bad), {{"FOO", "3"}});
    FAIL("expected BuildError");
  } catch (const cl::BuildError& e) {
    std::string msg = e.what();
    CHECK(msg.find("test/broken") != std::string::npos);
    CHECK(msg.find("-DFOO=3") != std::string::npos);
    CHECK_FALSE(e.buildLog().empty());
    CHECK(msg.find(e.buildLog()) != std::string::npos);
    CHECK(exitCodeFor(e) == 1);
  }
}

}  // namespace retex::test
