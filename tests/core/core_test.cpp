#include <cmath>
#include <fstream>

#include "core/error.h"
#include "core/fs.h"
#include "core/parse.h"
#include "core/rng.h"
#include "core/summary.h"
#include "support/test_support.h"

using namespace retex;

TEST_CASE("errors: message with subject, exit codes, call site", "[core]") {
  InvalidInput bad("cannot decode image", "photo.png");
  CHECK(std::string(bad.what()) == "cannot decode image (photo.png)");
  CHECK(exitCodeFor(bad) == 2);
  CHECK(exitCodeFor(InvalidArgument("x", "patch_size")) == 2);
  CHECK(exitCodeFor(Error("device lost")) == 1);
  CHECK(exitCodeFor(std::runtime_error("other")) == 1);
  Error multi("no match\n  a\n  b", "--device");
  CHECK(std::string(multi.what()) == "no match (--device)\n  a\n  b");
  try {
    RETEX_CHECK_INPUT(1 == 2, "mask.png", "mask is empty ({} px)", 0);
  } catch (const InvalidInput& e) {
    CHECK(std::string(e.what()) == "mask is empty (0 px) (mask.png)");
    CHECK(e.where().find("core_test.cpp:") == 0);
  }
}

TEST_CASE("writeFileAtomic writes whole files and leaves no temp files", "[core]") {
  auto dir = test::freshTempDir("atomic");
  auto p = dir / "sub" / "x.txt";
  writeFileAtomic(p, std::string("hello"));
  CHECK(readFile(p) == "hello");
  writeFileAtomic(p, std::string("replaced"));
  CHECK(readFile(p) == "replaced");
  int entries = 0;
  for (auto& e : std::filesystem::directory_iterator(dir / "sub")) entries += 1 + 0 * e.path().empty();
  CHECK(entries == 1);
  {
    AtomicFile f(dir / "never.txt");
    std::ofstream(f.tempPath()) << "partial";
  }  // not committed: the temp file is removed and the target never appears
  CHECK_FALSE(std::filesystem::exists(dir / "never.txt"));
  entries = 0;
  for (auto& e : std::filesystem::directory_iterator(dir)) entries += 1 + 0 * e.path().empty();
  CHECK(entries == 1);  // only "sub"
  CHECK_THROWS_AS(writeFileAtomic("/proc/forbidden/x", std::string("a")), Error);
}

TEST_CASE("readFile: missing file and directory are bad input", "[core]") {
  auto dir = test::freshTempDir("read");
  CHECK_THROWS_AS(readFile(dir / "missing"), InvalidInput);
  CHECK_THROWS_WITH(readFile(dir), Catch::Contains("directory"));
}

TEST_CASE("Rng is deterministic per seed and well spread", "[core]") {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    auto x = a.next();
    CHECK(x == b.next());
    (void)c.next();
  }
  CHECK(Rng(42).next() != Rng(43).next());
  Rng r(7);
  double sum = 0;
  int hist[10] = {0};
  for (int i = 0; i < 100000; ++i) {
    float u = r.uniform();
    REQUIRE(u >= 0.0f);
    REQUIRE(u < 1.0f);
    sum += u;
    hist[int(u * 10)]++;
  }
  CHECK(sum / 100000 == Approx(0.5).margin(0.01));
  for (int h : hist) CHECK(h == Approx(10000).margin(500));
  for (int i = 0; i < 1000; ++i) {
    int v = r.uniformInt(-3, 3);
    REQUIRE(v >= -3);
    REQUIRE(v <= 3);
  }
  CHECK(Rng(1).fork(5).next() == Rng(1).fork(5).next());
  CHECK(Rng(1).fork(5).next() != Rng(1).fork(6).next());
}

TEST_CASE("Summary records timings, quality, outputs and writes JSON", "[core]") {
  auto dir = test::freshTempDir("summary");
  Summary s("demo");
  { ScopedStage st(s, "stage1"); }
  s.addQuality("err", 0.5);
  s.addOutput("image", "a.png");
  s.write(dir / "summary.json");
  auto j = nlohmann::json::parse(readFile(dir / "summary.json"));
  CHECK(j["command"] == "demo");
  CHECK(j["timings_ms"]["stage1"].get<double>() >= 0.0);
  CHECK(j["quality"]["err"] == 0.5);
  CHECK(j["outputs"]["image"] == "a.png");
}

TEST_CASE("parseNumber / parseNumberList: whole items only, commas between", "[core]") {
  using retex::parseNumber;
  using retex::parseNumberList;
  CHECK(parseNumber("1.5") == 1.5);
  CHECK(parseNumber(" -2e3\t") == -2000.0);
  CHECK_FALSE(parseNumber("").has_value());
  CHECK_FALSE(parseNumber("  ").has_value());
  CHECK_FALSE(parseNumber("1.5x").has_value());
  CHECK_FALSE(parseNumber("1 2").has_value());
  CHECK_FALSE(parseNumber("x").has_value());
  REQUIRE(parseNumber("inf").has_value());  // parses; callers check finiteness
  CHECK_FALSE(std::isfinite(*parseNumber("inf")));
  CHECK_FALSE(std::isfinite(*parseNumber("1e999")));  // overflow: not finite
  const auto v = parseNumberList("1, 2 ,-3.25");
  REQUIRE(v.has_value());
  CHECK(*v == std::vector<double>{1.0, 2.0, -3.25});
  CHECK(parseNumberList("")->empty());
  std::string bad;
  CHECK_FALSE(parseNumberList("1,,2", &bad).has_value());
  CHECK(bad.empty());
  CHECK_FALSE(parseNumberList("1,2,", &bad).has_value());  // a trailing comma is an empty item
  CHECK_FALSE(parseNumberList("1,abc", &bad).has_value());
  CHECK(bad == "abc");
}
