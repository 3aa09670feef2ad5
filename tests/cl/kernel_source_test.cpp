#include <fstream>

#include "cl/kernel_source.h"
#include "cl/kernels.h"
#include "support/test_support.h"

namespace retex::test {

namespace {
void write(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << text;
}
}  // namespace

TEST_CASE("resolveKernelIncludes splices includes once with #line markers", "[cl]") {
  auto dir = freshTempDir("ksrc");
  write(dir / "common/a.clh", "#define A 1\n#include \"common/b.clh\"\n");
  write(dir / "common/b.clh", "#define B 2\n");
  write(dir / "m/k.cl", "// top\n#include \"common/a.clh\"\n  #include \"common/b.clh\"\nkernel void k() {}\n");
  std::string s = cl::resolveKernelIncludes(dir, "m/k.cl");
  CHECK(s.find("#define A 1") != std::string::npos);
  CHECK(s.find("#define B 2") != std::string::npos);
  CHECK(s.find("#define B 2") == s.rfind("#define B 2"));  // included once
  CHECK(s.find("#include") == std::string::npos);
  CHECK(s.find("#line 1 \"m/k.cl\"") == 0);
  CHECK(s.find("#line 1 \"common/a.clh\"") != std::string::npos);
  CHECK(s.find("#line 4 \"m/k.cl\"\nkernel void k()") != std::string::npos);  // line numbers stay true
}

TEST_CASE("resolveKernelIncludes reports missing files and cycles", "[cl]") {
  auto dir = freshTempDir("ksrc");
  write(dir / "x.cl", "#include \"common/missing.clh\"\n");
  CHECK_THROWS_WITH(cl::resolveKernelIncludes(dir, "x.cl"), Catch::Contains("missing.clh"));
  write(dir / "c1.clh", "#include \"c2.clh\"\n");
  write(dir / "c2.clh", "#include \"c1.clh\"\n");
  write(dir / "y.cl", "#include \"c1.clh\"\n");
  CHECK_THROWS_WITH(cl::resolveKernelIncludes(dir, "y.cl"), Catch::Contains("cycle"));
}

TEST_CASE("embedded kernels: every kernels/**/*.cl is present, resolved, hashed", "[cl]") {
  auto names = cl::embeddedKernelNames();
  for (std::string expected : {"imgproc/pyramid", "imgproc/resample", "imgproc/color"}) {
    CAPTURE(expected);
    CHECK(std::find(names.begin(), names.end(), expected) != names.end());
    auto ks = cl::kernelSource(expected);
    CHECK_FALSE(ks.from_disk);
    CHECK(ks.hash == cl::contentHash(ks.source));
    CHECK(ks.source.find("#include") == std::string::npos);
    // The embedded text equals a fresh resolution of the source tree.
    CHECK(ks.source == cl::resolveKernelIncludes(sourceDir() / "kernels", expected + ".cl"));
  }
  CHECK_THROWS_WITH(cl::kernelSource("nope/nothing"), Catch::Contains("unknown kernel 'nope/nothing'"));
}

TEST_CASE("contentHash is stable and sensitive", "[cl]") {
  CHECK(cl::contentHash("") == "cbf29ce484222325");
  CHECK(cl::contentHash("a") != cl::contentHash("b"));
  CHECK(cl::contentHash("abc").size() == 16);
}

}  // namespace retex::test
