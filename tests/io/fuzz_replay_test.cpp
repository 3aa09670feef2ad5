// Replays every committed fuzz input — the seed corpus (tests/fuzz/corpus/<target>/) and
// the inputs that once broke a loader (tests/fuzz/regressions/<target>/) — through the
// same entries the libFuzzer targets run (tests/fuzz/fuzz_entries.h). Each input must load
// or be rejected with retex::Error; any other exception fails the test, and a crash fails
// the process. The libFuzzer runs themselves are not part of the suite (docs/testing.md).
#include <algorithm>
#include <string>
#include <vector>

#include "fuzz/fuzz_entries.h"
#include "support/test_support.h"

namespace fs = std::filesystem;

namespace {

std::vector<fs::path> filesUnder(const fs::path& dir) {
  std::vector<fs::path> files;
  if (!fs::is_directory(dir)) return files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// Runs one input; true when it loaded, false when it was rejected with retex::Error.
// Any other exception escapes to Catch2 and fails the test case.
bool loads(const retex::fuzz::Entry& entry, const fs::path& file) {
  const std::string bytes = retex::test::readBytes(file);
  try {
    entry.run(bytes);
    return true;
  } catch (const retex::Error&) {
    return false;
  }
}

}  // namespace

TEST_CASE("fuzz seed corpus: every seed loads", "[io][fuzz]") {
  const fs::path root = retex::test::sourceDir() / "tests" / "fuzz" / "corpus";
  for (const auto& entry : retex::fuzz::kEntries) {
    CAPTURE(entry.target);
    const auto seeds = filesUnder(root / entry.target);
    CHECK(!seeds.empty());  // every target has a seed corpus
    for (const fs::path& file : seeds) {
      INFO(file.string());
      CHECK(loads(entry, file));
    }
  }
}

TEST_CASE("fuzz regression inputs load or throw retex::Error", "[io][fuzz]") {
  const fs::path root = retex::test::sourceDir() / "tests" / "fuzz" / "regressions";
  size_t replayed = 0;
  for (const auto& entry : retex::fuzz::kEntries) {
    CAPTURE(entry.target);
    for (const fs::path& file : filesUnder(root / entry.target)) {
      INFO(file.string());
      (void)loads(entry, file);  // either outcome is fine; a crash or another exception is not
      ++replayed;
    }
  }
  INFO("regression inputs replayed: " << replayed);
  SUCCEED();
}
