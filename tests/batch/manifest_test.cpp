// lib/batch: the manifest reader (structure, generators, errors naming job and field), SHA-256,
// content hashes, job locks and the dependency-aware scheduler.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "batch/manifest.h"
#include "batch/run.h"
#include "batch/store.h"
#include "core/error.h"
#include "support/test_support.h"

using namespace retex;
using namespace retex::batch;
using retex::test::freshTempDir;
using retex::test::writeBytes;

namespace {

// The InvalidInput a manifest text raises (its what()), "" when it parses.
std::string errorOf(const std::string& text, const fs::path& base = "/nonexistent-batch-base") {
  try {
    parseManifest(text, base, "m.json");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("batch manifest: jobs in order, options of every value type", "[batch]") {
  const Manifest m = parseManifest(R"({"retex_batch": 1, "jobs": [
      {"name": "a", "command": "synth", "options": {"--size": "32x32", "--block": 8, "--metrics": true,
                                                   "--exemplar": "x.png"}},
      {"name": "b", "command": "propagate", "options": {"--shapes": ["m1.obj", "m2.obj"], "--from": "@a"}}]})",
                                   "/base", "m.json");
  REQUIRE(m.jobs.size() == 2);
  CHECK(m.jobs[0].name == "a");
  CHECK(m.jobs[0].command == "synth");
  REQUIRE(m.jobs[0].options.size() == 4);
  CHECK(m.jobs[0].options[0].flag == "--size");  // the manifest's order, not sorted
  CHECK(m.jobs[0].options[1].value == 8);
  CHECK(m.jobs[0].options[2].value == true);
  CHECK(m.jobs[1].options[0].value.size() == 2);
  CHECK(m.jobs[1].where == "jobs[1]");
  CHECK(m.base_dir == "/base");
}

TEST_CASE("batch manifest: generators expand the cross product of globs and value lists", "[batch]") {
  const fs::path dir = freshTempDir("batch_glob");
  fs::create_directories(dir / "meshes");
  for (const char* n : {"b.obj", "a.obj", "c.ply", ".hidden.obj"}) writeBytes(dir / "meshes" / n, "x");
  const Manifest m = parseManifest(R"({"retex_batch": 1, "generate": [
      {"name": "{mesh.stem}-{size}", "command": "synth",
       "for_each": {"mesh": {"glob": "meshes/*.obj"}, "size": ["16x16", "32x32"]},
       "options": {"--exemplar": "{mesh}", "--size": "{size}", "--tag": ["{mesh.name}", 3]}}]})",
                                   dir, "m.json");
  REQUIRE(m.jobs.size() == 4);
  CHECK(m.jobs[0].name == "a-16x16");
  CHECK(m.jobs[1].name == "a-32x32");
  CHECK(m.jobs[2].name == "b-16x16");
  CHECK(m.jobs[3].name == "b-32x32");
  CHECK(m.jobs[2].options[0].value == "meshes/b.obj");
  CHECK(m.jobs[3].options[1].value == "32x32");
  CHECK(m.jobs[0].options[2].value == nlohmann::json::array({"a.obj", 3}));
  CHECK(m.jobs[3].where == "generate[0] #3");
  CHECK(globFiles("meshes/*.ply", dir, 100) == std::vector<std::string>{"meshes/c.ply"});
  CHECK(globFiles("meshes/?.obj", dir, 100).size() == 2);
  CHECK(globFiles("none/*.obj", dir, 100).empty());
  CHECK_THROWS_AS(globFiles("*/a.obj", dir, 100), InvalidInput);
  CHECK_THROWS_AS(globFiles("meshes/*", dir, 2), InvalidInput);  // more matches than allowed
}

TEST_CASE("batch manifest: bad structure is refused naming the field", "[batch]") {
  struct Case {
    const char* text;
    const char* field;
    const char* needle;
  };
  const Case cases[] = {
      {"[1]", "m.json", "must be a JSON object"},
      {"{", "m.json", "not valid JSON"},
      {R"({"jobs": []})", "m.json retex_batch", "'retex_batch' must be 1"},
      {R"({"retex_batch": 2, "jobs": []})", "m.json retex_batch", "must be 1"},
      {R"({"retex_batch": 1})", "m.json jobs", "no jobs"},
      {R"({"retex_batch": 1, "jobz": []})", "m.json .jobz", "unknown key"},
      {R"({"retex_batch": 1, "jobs": {}})", "m.json jobs", "must be an array"},
      {R"({"retex_batch": 1, "jobs": [{"command": "synth"}]})", "m.json jobs[0].name", "'name' is required"},
      {R"({"retex_batch": 1, "jobs": [{"name": "a"}]})", "m.json jobs[0].command", "job 'a': 'command' is required"},
      {R"({"retex_batch": 1, "jobs": [{"name": "a/b", "command": "synth"}]})", "m.json jobs[0].name", "must be 1..100"},
      {R"({"retex_batch": 1, "jobs": [{"name": "..", "command": "synth"}]})", "m.json jobs[0].name", "must be 1..100"},
      {R"({"retex_batch": 1, "jobs": [{"name": "a", "command": "synth"}, {"name": "a", "command": "synth"}]})",
       "m.json jobs[1].name", "job 'a': duplicated output name"},
      {R"({"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "options": []}]})", "m.json jobs[0].options",
       "must be an object"},
      {R"({"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "options": {"size": 1}}]})",
       "m.json jobs[0].options.size", "must be a flag"},
      {R"({"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "options": {"--size": null}}]})",
       "m.json jobs[0].options.--size", "job 'a': option --size must be"},
      {R"({"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "options": {"--s": [{"x": 1}]}}]})",
       "m.json jobs[0].options.--s", "array items"},
      {R"({"retex_batch": 1, "jobs": [{"name": "a", "command": "synth", "extra": 1}]})", "m.json jobs[0].extra",
       "unknown key"},
      {R"({"retex_batch": 1, "generate": [{"name": "g", "command": "synth"}]})", "m.json generate[0].for_each",
       "'for_each' must be"},
      {R"({"retex_batch": 1, "generate": [{"name": "g", "command": "synth", "for_each": {"x": [1, 2]}}]})",
       "m.json generate[0].name", "duplicated output name"},
      {R"({"retex_batch": 1, "generate": [{"name": "g{y}", "command": "synth", "for_each": {"x": [1]}}]})",
       "m.json generate[0].name", "'{y}' names no variable"},
      {R"({"retex_batch": 1, "generate": [{"name": "g{x.ext}", "command": "synth", "for_each": {"x": [1]}}]})",
       "m.json generate[0].name", "the parts are"},
      {R"({"retex_batch": 1, "generate": [{"name": "g{x", "command": "synth", "for_each": {"x": [1]}}]})",
       "m.json generate[0].name", "unclosed"},
      {R"({"retex_batch": 1, "generate": [{"name": "{x}", "command": "synth", "for_each": {"x": {"glob": "*.obj"}}}]})",
       "m.json generate[0].for_each.x.glob", "no file matches"},
      {R"({"retex_batch": 1, "generate": [{"name": "{x}", "command": "synth", "for_each": {"x": []}}]})",
       "m.json generate[0].for_each.x", "no values"},
      {R"({"retex_batch": 1, "generate": [{"name": "{x}", "command": "synth", "for_each": {"1x": [1]}}]})",
       "m.json generate[0].for_each.1x", "variable name"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.text);
    const std::string e = errorOf(c.text);
    CHECK(e.find(c.needle) != std::string::npos);
    CHECK(e.find(std::string("(") + c.field) != std::string::npos);
  }
  // A cross product over the job limit is refused before it is built.
  ManifestLimits small;
  small.max_jobs = 10;
  CHECK_THROWS_AS(parseManifest(R"({"retex_batch": 1, "generate": [{"name": "{a}{b}", "command": "synth",
                                    "for_each": {"a": [1,2,3,4], "b": [1,2,3]}}]})",
                                "/x", "m.json", small),
                  InvalidInput);
}

TEST_CASE("batch options structs reject nonsense naming the field", "[batch]") {
  ManifestLimits limits;
  limits.max_jobs = 0;
  CHECK_THROWS_WITH(limits.check(), Catch::Contains("max_jobs"));
  RunSettings s;
  CHECK_THROWS_WITH(s.check(), Catch::Contains("out_dir"));
  s.out_dir = "/tmp/x";
  s.timeout_s = -1;
  CHECK_THROWS_WITH(s.check(), Catch::Contains("timeout_s"));
  s.timeout_s = 0;
  s.isolate = true;
  CHECK_THROWS_AS(s.check(), InvalidArgument);
  s.exe = "/bin/true";
  CHECK_NOTHROW(s.check());
}

TEST_CASE("batch sha256 matches the FIPS 180-4 examples", "[batch]") {
  auto hex = [](const std::string& s) {
    Sha256 h;
    h.update(s);
    return h.hexDigest();
  };
  CHECK(hex("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(hex("abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq") ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // Fed in pieces across block boundaries: the same digest.
  Sha256 h;
  const std::string a(1000, 'a');
  for (int i = 0; i < 1000; ++i) h.update(a.data(), 1000);
  CHECK(h.hexDigest() == "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST_CASE("batch job hash: command, options and input contents, folders recursively", "[batch]") {
  const fs::path dir = freshTempDir("batch_hash");
  writeBytes(dir / "a.png", "one");
  fs::create_directories(dir / "folder" / "sub");
  writeBytes(dir / "folder" / "sub" / "x.txt", "x");
  writeBytes(dir / "folder" / "y.txt", "y");
  const std::vector<std::string> in{(dir / "a.png").string(), (dir / "folder").string()};
  const std::string h0 = hashJob("synth", {"--size", "8x8"}, in);
  CHECK(h0.size() == 64);
  CHECK(hashJob("synth", {"--size", "8x8"}, in) == h0);
  CHECK(hashJob("inpaint", {"--size", "8x8"}, in) != h0);
  CHECK(hashJob("synth", {"--size", "9x8"}, in) != h0);
  CHECK(hashJob("synth", {"--size", "8x", "8"}, in) != h0);  // word boundaries count
  writeBytes(dir / "folder" / "sub" / "x.txt", "X");
  const std::string h1 = hashJob("synth", {"--size", "8x8"}, in);
  CHECK(h1 != h0);
  // Temporaries and the lock inside a folder input do not count.
  writeBytes(dir / "folder" / ".y.txt.tmp-1", "debris");
  writeBytes(dir / "folder" / "job.lock", "{}");
  CHECK(hashJob("synth", {"--size", "8x8"}, in) == h1);
  writeBytes(dir / "a.png", "two");
  CHECK(hashJob("synth", {"--size", "8x8"}, in) != h1);
  CHECK_THROWS_AS(hashJob("synth", {}, {(dir / "missing.png").string()}), InvalidInput);
}

TEST_CASE("batch job locks: exclusive, a dead process's lock is taken over, a live one is not", "[batch]") {
  const fs::path dir = freshTempDir("batch_lock");
  const fs::path lock = dir / "job.lock";
  {
    auto a = JobLock::acquire(lock);
    REQUIRE(a);
    CHECK(fs::exists(lock));
    CHECK_FALSE(JobLock::acquire(lock));  // held by this (live) process
    bool alive = false;
    CHECK(JobLock::holder(lock, &alive) == fmt::format("{}:{}", hostName(), ::getpid()));
    CHECK(alive);
  }
  CHECK_FALSE(fs::exists(lock));  // released on destruction
  // A lock of a process that no longer runs on this host: stale.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status;
  ::waitpid(child, &status, 0);
  writeBytes(lock, nlohmann::json{{"host", hostName()}, {"pid", long(child)}}.dump());
  {
    auto b = JobLock::acquire(lock);
    CHECK(b);
    bool alive = false;
    JobLock::holder(lock, &alive);
    CHECK(alive);  // now ours
  }
  // A dead worker's lock with a live child (an --isolate job orphaned) is still held.
  writeBytes(lock, nlohmann::json{{"host", hostName()}, {"pid", long(child)}, {"child", long(::getpid())}}.dump());
  CHECK_FALSE(JobLock::acquire(lock));
  {
    bool alive = false;
    CHECK(JobLock::holder(lock, &alive) == fmt::format("{}:{}+{}", hostName(), child, ::getpid()));
    CHECK(alive);
  }
  // Another host's lock is respected even with a pid that does not exist here.
  writeBytes(lock, nlohmann::json{{"host", hostName() + "-elsewhere"}, {"pid", long(child)}}.dump());
  CHECK_FALSE(JobLock::acquire(lock));
}

TEST_CASE("batch scheduler: dependencies first, dependents of a failed job blocked", "[batch]") {
  std::vector<Job> jobs(5);
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    jobs[i].index = i;
    jobs[i].name = fmt::format("j{}", i);
  }
  jobs[1].deps = {0};
  jobs[2].deps = {1};
  jobs[4].deps = {3};
  Scheduler s(jobs);
  auto outcome = [&](std::size_t i, const char* status) {
    Outcome o;
    o.index = i;
    o.name = jobs[i].name;
    o.status = status;
    return o;
  };
  CHECK(s.next() == std::optional<std::size_t>(0));
  CHECK(s.next() == std::optional<std::size_t>(3));  // 1, 2 and 4 wait
  CHECK_FALSE(s.next());
  CHECK(s.finish(outcome(0, "skipped")).empty());
  CHECK(s.next() == std::optional<std::size_t>(1));
  const auto blocked = s.finish(outcome(3, "failed"));
  REQUIRE(blocked.size() == 1);
  CHECK(blocked[0].name == "j4");
  CHECK(blocked[0].status == "blocked");
  CHECK_FALSE(s.next());
  s.requeue(1);  // its worker was lost
  CHECK(s.next() == std::optional<std::size_t>(1));
  CHECK(s.finish(outcome(1, "done")).empty());
  CHECK(s.next() == std::optional<std::size_t>(2));
  CHECK_FALSE(s.allFinished());
  s.finish(outcome(2, "done"));
  CHECK(s.allFinished());
}
