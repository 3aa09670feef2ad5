// corrections.json (lib/io/corrections_json): the accepted form, every bad input naming the file.
#include <string>
#include <utility>

#include "core/error.h"
#include "io/corrections_json.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("corrections.json: entries in file order, extra keys ignored", "[io]") {
  const auto c = io::parseCorrections(
      R"({"format": "retex-corrections", "corrections": [{"frame": 12, "point": 3, "x": 101.5, "y": 40.25},
          {"frame": 2, "point": 3, "x": 1e2, "y": -4, "comment": "dragged"}, {"frame": 12, "point": 4, "x": 0, "y": 0}]})",
      "c.json", io::CorrectionLimits{13, 5});
  REQUIRE(c.size() == 3);
  CHECK(c[0].frame == 12);
  CHECK(c[0].point == 3);
  CHECK(c[0].pos == cv::Point2f(101.5f, 40.25f));
  CHECK(c[1].frame == 2);
  CHECK(c[1].pos == cv::Point2f(100.0f, -4.0f));
  CHECK(c[2].point == 4);
  CHECK(io::parseCorrections(R"({"corrections": []})", "c.json").empty());
  // Without limits any index is accepted.
  CHECK(io::parseCorrections(R"({"corrections": [{"frame": 900, "point": 70000, "x": 1, "y": 2}]})", "c.json").size() == 1);
}

TEST_CASE("corrections.json: bad input is rejected naming the file", "[io]") {
  const std::pair<const char*, const char*> cases[] = {
      {"not json", "not valid JSON"},
      {"", "not valid JSON"},
      {"[]", "JSON object"},
      {R"({"fixes": []})", "no \"corrections\" key"},
      {R"({"corrections": {"frame": 1}})", "must be an array"},
      {R"({"corrections": [[1, 2, 3, 4]]})", "corrections[0] must be an object"},
      {R"({"corrections": [{"point": 1, "x": 1, "y": 2}]})", "corrections[0] has no \"frame\""},
      {R"({"corrections": [{"frame": 1, "x": 1, "y": 2}]})", "has no \"point\""},
      {R"({"corrections": [{"frame": 1, "point": 1, "y": 2}]})", "has no \"x\""},
      {R"({"corrections": [{"frame": 1, "point": 1, "x": 2}]})", "has no \"y\""},
      {R"({"corrections": [{"frame": 1.5, "point": 1, "x": 1, "y": 2}]})", "corrections[0].frame must be an integer"},
      {R"({"corrections": [{"frame": -1, "point": 1, "x": 1, "y": 2}]})", "corrections[0].frame must be in [0,"},
      {R"({"corrections": [{"frame": 1, "point": "3", "x": 1, "y": 2}]})", "corrections[0].point must be an integer"},
      {R"({"corrections": [{"frame": 1, "point": 99999999999, "x": 1, "y": 2}]})", "corrections[0].point must be in"},
      {R"({"corrections": [{"frame": 10, "point": 1, "x": 1, "y": 2}]})", "frame 10 is out of range: the clip has 10 frames"},
      {R"({"corrections": [{"frame": 1, "point": 5, "x": 1, "y": 2}]})", "point 5 is out of range: the mesh has 5 points"},
      {R"({"corrections": [{"frame": 1, "point": 1, "x": null, "y": 2}]})", "corrections[0].x must be a number"},
      {R"({"corrections": [{"frame": 1, "point": 1, "x": 1, "y": 1e300}]})", "finite"},
      {R"({"corrections": [{"frame": 1, "point": 1, "x": 1e999, "y": 1}]})", "number overflow"},
      {R"({"corrections": [{"frame": 1, "point": 1, "x": 1, "y": 2}, {"frame": 1, "point": 1, "x": 3, "y": 4}]})",
       "corrections[1] corrects point 1 in frame 1 a second time"},
  };
  for (const auto& [text, want] : cases) {
    CAPTURE(text);
    try {
      (void)io::parseCorrections(text, "fix.json", io::CorrectionLimits{10, 5});
      FAIL("accepted");
    } catch (const InvalidInput& e) {
      CHECK(e.subject() == "fix.json");
      CHECK_THAT(e.what(), Catch::Matchers::Contains(want));
      CHECK_THAT(e.what(), Catch::Matchers::Contains("(fix.json)"));
    }
  }
}

TEST_CASE("corrections.json: readCorrections names the path, missing file is InvalidInput", "[io]") {
  const auto dir = freshTempDir("corrections");
  const auto path = dir / "c.json";
  writeBytes(path, R"({"corrections": [{"frame": 0, "point": 0, "x": 3, "y": 4}]})");
  const auto c = io::readCorrections(path, io::CorrectionLimits{1, 1});
  REQUIRE(c.size() == 1);
  CHECK(c[0].pos == cv::Point2f(3, 4));
  try {
    (void)io::readCorrections(path, io::CorrectionLimits{1, 0});
    FAIL("accepted");
  } catch (const InvalidInput& e) {
    CHECK(e.subject() == path.string());
  }
  CHECK_THROWS_AS(io::readCorrections(dir / "missing.json"), InvalidInput);
}

}  // namespace retex::test
