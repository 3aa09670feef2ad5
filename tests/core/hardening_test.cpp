// lib/core pieces of issue 18: temporary names and the stale sweep, StagedDir's merge,
// the inputs-kept check, interruption without the CLI, host memory, sanitized quotes.
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <string>

#include <unistd.h>

#include "core/error.h"
#include "core/fs.h"
#include "core/interrupt.h"
#include "core/memory.h"
#include "support/test_support.h"

namespace retex::test {

namespace {
// A PID above the kernel's pid_max (4194304): never alive.
const std::string kDeadPid = "999999999";
}  // namespace

TEST_CASE("temporarySibling: short names keep their name, long ones fit the file-name limit", "[core][hardening]") {
  const fs::path t = temporarySibling(fs::path("dir") / "out.png", "tmp", 3);
  CHECK(t.parent_path() == fs::path("dir"));
  CHECK(t.filename().string() == ".out.png.tmp-" + std::to_string(::getpid()) + "-3");
  // A 255-byte name (the limit) with multi-byte characters near the cut.
  std::string name;
  while (name.size() < 251) name += "\xC3\xA9";  // é
  name = name.substr(0, 250) + ".png";
  REQUIRE(name.size() == 254);
  const std::string a = temporarySibling(name, "tmp", 12345).filename().string();
  const std::string b = temporarySibling(name + "x", "tmp", 12345).filename().string();
  CHECK(a.size() <= 255);
  CHECK(a != b);  // the hash keeps different long names apart
  CHECK(validUtf8(a));
}

TEST_CASE("removeStaleTemporaries: removes a dead process's temporaries only, and puts back a half-replaced entry",
          "[core][hardening]") {
  const fs::path dir = freshTempDir("stale_sweep");
  writeBytes(dir / (".a.png.tmp-" + kDeadPid + "-0"), "dead");
  fs::create_directories(dir / (".out.tmp-" + kDeadPid) / "inner");
  writeBytes(dir / (".b.png.tmp-" + std::to_string(::getpid()) + "-0"), "alive");
  writeBytes(dir / ".hidden", "the user's");
  writeBytes(dir / ".c.tmp-notapid", "not ours");
  writeBytes(dir / (".summary.json.old-" + kDeadPid), "previous");  // summary.json is missing: restored
  writeBytes(dir / "shape.obj", "new");
  writeBytes(dir / (".shape.obj.old-" + kDeadPid), "old");  // shape.obj exists: removed
  removeStaleTemporaries(dir);
  CHECK_FALSE(fs::exists(dir / (".a.png.tmp-" + kDeadPid + "-0")));
  CHECK_FALSE(fs::exists(dir / (".out.tmp-" + kDeadPid)));
  CHECK(fs::exists(dir / (".b.png.tmp-" + std::to_string(::getpid()) + "-0")));
  CHECK(fs::exists(dir / ".hidden"));
  CHECK(fs::exists(dir / ".c.tmp-notapid"));
  CHECK(readBytes(dir / "summary.json") == "previous");
  CHECK(readBytes(dir / "shape.obj") == "new");
  CHECK_FALSE(fs::exists(dir / (".shape.obj.old-" + kDeadPid)));
}

TEST_CASE("StagedDir: into a previous output it replaces only the entries it wrote, clean replaces all",
          "[core][hardening]") {
  const fs::path dir = freshTempDir("staged_merge");
  const fs::path out = dir / "out";
  {
    StagedDir s(out, "output");
    writeBytes(s.create() / "summary.json", "1");
    fs::create_directories(s.create() / "a");
    writeBytes(s.create() / "a" / "x", "a1");
    s.commit();
  }
  {
    StagedDir s(out, "output");
    CHECK(s.mergesIntoPrevious());
    writeBytes(s.create() / "summary.json", "2");
    fs::create_directories(s.create() / "b");
    writeBytes(s.create() / "b" / "x", "b2");
    s.commit();
  }
  CHECK(readBytes(out / "summary.json") == "2");
  CHECK(readBytes(out / "a" / "x") == "a1");
  CHECK(readBytes(out / "b" / "x") == "b2");
  {
    StagedDir s(out, "output");
    writeBytes(s.create() / "summary.json", "3");
    // Destroyed without commit: the previous output stays, the temporary goes.
  }
  CHECK(readBytes(out / "summary.json") == "2");
  {
    StagedDir s(out, "output", "summary.json", /*clean=*/true);
    CHECK_FALSE(s.mergesIntoPrevious());
    writeBytes(s.create() / "summary.json", "4");
    s.commit();
  }
  CHECK(readBytes(out / "summary.json") == "4");
  CHECK_FALSE(fs::exists(out / "a"));
  CHECK_FALSE(fs::exists(out / "b"));
  for (const auto& e : fs::directory_iterator(dir)) CHECK(e.path().filename() == "out");
  // Not a previous output: refused before any work.
  fs::create_directories(dir / "mine");
  writeBytes(dir / "mine" / "notes.txt", "x");
  CHECK_THROWS_AS(StagedDir(dir / "mine", "output"), InvalidInput);
}

TEST_CASE("checkOutputSparesInputs: same file, links, and folders holding an input", "[core][hardening]") {
  const fs::path dir = freshTempDir("spares_inputs");
  writeBytes(dir / "in.png", "x");
  fs::create_directories(dir / "sub" / "deep");
  writeBytes(dir / "sub" / "deep" / "m.obj", "y");
  fs::create_symlink(dir / "in.png", dir / "link.png");
  fs::create_hard_link(dir / "in.png", dir / "hard.png");
  const std::vector<NamedPath> inputs{{dir / "in.png", "--image"}, {dir / "sub" / "deep" / "m.obj", "--mesh"}, {"", "--none"}};
  CHECK_NOTHROW(checkOutputSparesInputs(dir / "new.png", "-o", inputs));
  CHECK_NOTHROW(checkOutputSparesInputs(dir / "absent" / "x", "-o", inputs));
  CHECK_NOTHROW(checkOutputSparesInputs("", "-o", inputs));
  for (const fs::path& out : {dir / "in.png", dir / "link.png", dir / "hard.png", dir / "sub" / ".." / "in.png"}) {
    INFO(out);
    try {
      checkOutputSparesInputs(out, "-o", inputs);
      FAIL("not refused");
    } catch (const InvalidInput& e) {
      CHECK(e.subject() == "-o");
      CHECK(std::string(e.what()).find("is the input --image") != std::string::npos);
    }
  }
  for (const fs::path& out : {dir, dir / "sub", dir / "sub" / "deep"}) {
    INFO(out);
    CHECK_THROWS_WITH(checkOutputSparesInputs(out, "-o", inputs), Catch::Contains("holds the input"));
  }
  // A sibling folder holds nothing of the inputs.
  fs::create_directories(dir / "other");
  CHECK_NOTHROW(checkOutputSparesInputs(dir / "other", "-o", inputs));
}

TEST_CASE("interruption without the CLI: stopPoint and exit codes", "[core][hardening]") {
  CHECK(interruptSignal() == 0);
  CHECK_NOTHROW(checkInterrupt());
  CHECK(exitCodeFor(Interrupted(SIGINT)) == 130);
  CHECK(exitCodeFor(Interrupted(SIGTERM)) == 143);
  CHECK(std::string(Interrupted(SIGINT).what()) == "interrupted by SIGINT");
  // Without installInterruptHandling() the hook throws right away instead of signalling.
  ::setenv("RETEX_TEST_STOP_AT", "unit.point:TERM", 1);
  CHECK_NOTHROW(stopPoint("unit.other"));
  try {
    stopPoint("unit.point");
    FAIL("no Interrupted");
  } catch (const Interrupted& e) {
    CHECK(e.signal() == SIGTERM);
  }
  ::unsetenv("RETEX_TEST_STOP_AT");
  CHECK_NOTHROW(stopPoint("unit.point"));
}

TEST_CASE("host memory: the tightest limit, and a check that names it", "[core][hardening]") {
  const HostMemory m = availableHostMemory();
  CHECK(m.available > 0);
  CHECK_FALSE(m.limit.empty());
  ::setenv("RETEX_HOST_MEM_LIMIT", "64M", 1);
  const HostMemory capped = availableHostMemory();
  CHECK(capped.available == 64ull << 20);
  CHECK(capped.limit == "RETEX_HOST_MEM_LIMIT");
  CHECK_NOTHROW(checkHostMemory(1 << 20, "a small thing"));
  try {
    checkHostMemory(1ull << 30, "the big thing", "--size");
    FAIL("not refused");
  } catch (const OutOfMemory& e) {
    CHECK(exitCodeFor(e) == 1);
    CHECK(e.subject() == "--size");
    const std::string w = e.what();
    CHECK(w.find("the big thing needs 1.00 GiB") != std::string::npos);
    CHECK(w.find("64.0 MiB available (RETEX_HOST_MEM_LIMIT)") != std::string::npos);
  }
  ::unsetenv("RETEX_HOST_MEM_LIMIT");
  CHECK(parseByteSize("123") == 123u);
  CHECK(parseByteSize("2K") == 2048u);
  CHECK(parseByteSize("3g") == 3ull << 30);
  CHECK_FALSE(parseByteSize("").has_value());
  CHECK_FALSE(parseByteSize("M").has_value());
  CHECK_FALSE(parseByteSize("-1").has_value());
  CHECK_FALSE(parseByteSize("1.5G").has_value());
}

TEST_CASE("sanitized and validUtf8", "[core][hardening]") {
  CHECK(sanitized("plain text") == "plain text");
  CHECK(sanitized("caf\xC3\xA9") == "caf\xC3\xA9");
  CHECK(sanitized("a\x1b[31mb\nc") == "a\\x1b[31mb\\x0ac");
  CHECK(sanitized("caf\xE9") == "caf\\xe9");
  CHECK(sanitized("back\\slash") == "back\\x5cslash");
  CHECK(sanitized(std::string(100, 'z'), 10) == std::string(10, 'z') + "...");
  CHECK(validUtf8("caf\xC3\xA9 \xF0\x9F\x99\x82"));
  CHECK_FALSE(validUtf8("caf\xE9"));
  CHECK_FALSE(validUtf8("\xC0\xAF"));          // overlong '/'
  CHECK_FALSE(validUtf8("\xED\xA0\x80"));      // a surrogate
  CHECK_FALSE(validUtf8("\xF4\x90\x80\x80"));  // above U+10FFFF
  CHECK_FALSE(validUtf8("\xE2\x82"));          // cut short
}

}  // namespace retex::test
