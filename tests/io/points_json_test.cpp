// points.json / tracks.json (lib/io/points_json): both accepted forms, every bad input, round trip.
#include <cmath>

#include "core/error.h"
#include "io/points_json.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("points.json: pairs and objects, ids optional", "[io]") {
  auto a = io::parsePoints(R"({"points": [[1, 2], [3.5, -4.25]]})", "p.json");
  REQUIRE(a.points.size() == 2);
  CHECK(a.ids == std::vector<int>{0, 1});
  CHECK(a.points[1] == cv::Point2f(3.5f, -4.25f));
  auto b = io::parsePoints(R"({"points": [{"id": 7, "x": 1, "y": 2}, {"x": 5e1, "y": 0.5}], "other": true})", "p.json");
  CHECK(b.ids == std::vector<int>{7, 1});
  CHECK(b.points[1] == cv::Point2f(50.0f, 0.5f));
}

TEST_CASE("points.json: bad input is rejected with a clear message naming the file", "[io]") {
  const std::pair<const char*, const char*> cases[] = {
      {"not json at all", "not valid JSON"},
      {"", "not valid JSON"},
      {"[[1, 2]]", "JSON object"},
      {R"({"pts": [[1, 2]]})", "no \"points\" key"},
      {R"({"points": {"x": 1}})", "must be an array"},
      {R"({"points": []})", "empty"},
      {R"({"points": [[1, "2"]]})", "points[0][1] must be a number"},
      {R"({"points": [[1, 2, 3]]})", "points[0] must be an array [x, y]"},
      {R"({"points": [[1, 2], {"x": 1, "y": 2}]})", "points[1] must be an array"},
      {R"({"points": [{"x": 1, "y": 2}, [1, 2]]})", "points[1] must be an object"},
      {R"({"points": [{"x": 1}]})", "needs \"x\" and \"y\""},
      {R"({"points": [{"x": null, "y": 1}]})", "points[0].x must be a number"},
      {R"({"points": [[1e999, 2]]})", "number overflow"},
      {R"({"points": [[-1e300, 2]]})", "finite"},
      {R"({"points": [[NaN, 2]]})", "not valid JSON"},
      {R"({"points": [[Infinity, 2]]})", "not valid JSON"},
      {R"({"points": [{"id": 1, "x": 0, "y": 0}, {"id": 1, "x": 2, "y": 2}]})", "duplicate point id 1"},
      {R"({"points": [{"id": 1, "x": 0, "y": 0}, {"x": 2, "y": 2}]})", "duplicate point id 1"},
      {R"({"points": [{"id": 1.5, "x": 0, "y": 0}]})", "must be an integer"},
      {R"({"points": [{"id": -2, "x": 0, "y": 0}]})", "must be in [0,"},
      {R"({"points": [{"id": 99999999999, "x": 0, "y": 0}]})", "must be in [0,"},
      {R"({"points": [{"id": "a", "x": 0, "y": 0}]})", "must be an integer"},
  };
  for (const auto& [text, message] : cases) {
    CAPTURE(text);
    try {
      (void)io::parsePoints(text, "bad.json");
      FAIL("accepted");
    } catch (const InvalidInput& e) {
      CHECK_THAT(e.what(), Catch::Contains(message));
      CHECK_THAT(e.what(), Catch::Contains("bad.json"));
    }
  }
  CHECK_THROWS_AS(io::readPoints(freshTempDir("points") / "missing.json"), InvalidInput);
}

TEST_CASE("tracks.json: written atomically, read back, bad shapes rejected", "[io]") {
  io::Tracks t;
  t.key_frame = 1;
  t.frames = 3;
  t.ids = {4, 9};
  t.samples.assign(3, std::vector<io::TrackSample>(2));
  t.samples[0][0] = {{1.25f, 2.5f}, 0.75f, true};
  t.samples[1][0] = {{1.5f, 2.75f}, 1.0f, true};
  t.samples[1][1] = {{10.0f, 20.0f}, 1.0f, true};
  t.samples[2][1] = {{10.125f, 20.5f}, 0.5f, true};
  const auto dir = freshTempDir("tracks");
  io::writeTracks(dir / "tracks.json", t);
  const auto back = io::parseTracks(readBytes(dir / "tracks.json"), "tracks.json");
  CHECK(back.key_frame == 1);
  CHECK(back.frames == 3);
  CHECK(back.ids == t.ids);
  CHECK_FALSE(back.samples[0][1].valid);
  CHECK_FALSE(back.samples[2][0].valid);
  CHECK(back.samples[2][1].valid);
  CHECK(back.samples[2][1].pos == cv::Point2f(10.125f, 20.5f));
  CHECK(back.samples[0][0].confidence == 0.75f);
  // Only the target remains in the folder (no temporaries).
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  CHECK(files == 1);
  // Inconsistent shapes are a programming error, not written.
  io::Tracks bad = t;
  bad.samples.pop_back();
  CHECK_THROWS_AS(io::writeTracks(dir / "bad.json", bad), Error);
  CHECK_FALSE(std::filesystem::exists(dir / "bad.json"));
  const char* bad_files[] = {
      "{",
      R"({"frames": 1, "points": []})",
      R"({"key_frame": 2, "frames": 1, "points": []})",
      R"({"key_frame": 0, "frames": 2, "points": [{"id": 0, "track": [null]}]})",
      R"({"key_frame": 0, "frames": 1, "points": [{"id": 0, "track": [[1, 2]]}]})",
      R"({"key_frame": 0, "frames": 1, "points": [{"id": 0, "track": [[1, 2, 1.5]]}]})",
      R"({"key_frame": 0, "frames": 1, "points": [{"id": 0, "track": [null]}, {"id": 0, "track": [null]}]})",
      R"({"key_frame": 0, "frames": 1, "points": [{"track": [null]}]})",
  };
  for (const char* text : bad_files) {
    CAPTURE(text);
    CHECK_THROWS_AS(io::parseTracks(text, "t.json"), InvalidInput);
  }
}

}  // namespace retex::test
