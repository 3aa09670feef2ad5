#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "geom/camera.h"
#include "support/test_support.h"

namespace retex::test {

namespace {
geom::Camera sampleCamera(bool ortho) {
  geom::Camera c = geom::lookAt({1.5, -2.0, 3.25}, {0.1, 0.2, -0.3}, {0, 1, 0});
  c.width = 640;
  c.height = 360;
  c.K = cv::Matx33d(512.25, 0.5, 321.75, 0, 498.5, 179.125, 0, 0, 1);
  c.orthographic = ortho;
  return c;
}

std::string messageOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "no exception";
}
}  // namespace

TEST_CASE("Camera JSON round trip, pinhole and orthographic", "[geom]") {
  const auto dir = freshTempDir("camera");
  for (bool ortho : {false, true}) {
    CAPTURE(ortho);
    const geom::Camera c = sampleCamera(ortho);
    const auto path = dir / (ortho ? "ortho.json" : "pinhole.json");
    geom::writeCamera(path, c);
    const auto j = nlohmann::json::parse(readBytes(path));
    CHECK(j.contains("orthographic") == ortho);
    CHECK(j.at("K").size() == 3);
    const geom::Camera r = geom::readCamera(path);
    CHECK(r.width == 640);
    CHECK(r.height == 360);
    CHECK(r.orthographic == ortho);
    CHECK(cv::norm(r.K - c.K) == 0);
    CHECK(cv::norm(r.R - c.R) == 0);
    CHECK(cv::norm(r.t - c.t) == 0);
  }
}

TEST_CASE("Camera project and unproject are inverse, with pixel centres at integer + 0.5", "[geom]") {
  for (bool ortho : {false, true}) {
    CAPTURE(ortho);
    const geom::Camera c = sampleCamera(ortho);
    for (cv::Vec3d X : {cv::Vec3d(0.1, 0.2, -0.3), cv::Vec3d(0.5, -0.4, 0.2), cv::Vec3d(-0.7, 0.3, 0.9)}) {
      const cv::Vec3d p = c.project(X);
      CHECK(cv::norm(c.unproject(p[0], p[1], p[2]) - X) < 1e-9);
    }
    // The target of lookAt is on the optical axis: it projects to the principal point.
    const cv::Vec3d p = c.project({0.1, 0.2, -0.3});
    CHECK(p[0] == Approx(321.75).margin(1e-9));
    CHECK(p[1] == Approx(179.125).margin(1e-9));
    CHECK(p[2] > 0);
  }
  // Up on screen is world +y: a point above the target has a smaller v.
  const geom::Camera c = sampleCamera(false);
  CHECK(c.project({0.1, 0.5, -0.3})[1] < c.project({0.1, 0.2, -0.3})[1]);
  CHECK(cv::norm(c.center() - cv::Vec3d(1.5, -2.0, 3.25)) < 1e-12);
  CHECK_THROWS_AS(geom::lookAt({0, 0, 0}, {0, 5, 0}, {0, 1, 0}), InvalidArgument);
}

TEST_CASE("readCamera reads the bundled sample camera", "[geom]") {
  const auto c = geom::readCamera(sourceDir() / "apps/retex/sample/pello_permissive/camera.json");
  CHECK(c.width == 512);
  CHECK(c.height == 512);
  CHECK(c.K(0, 0) == Approx(711.1111111111111));
  CHECK(c.K(0, 2) == 256.0);
  CHECK_FALSE(c.orthographic);
  CHECK(c.t[2] == Approx(3.196476936340332));
}

TEST_CASE("readCamera rejects bad files with InvalidInput naming the file", "[geom]") {
  const auto dir = freshTempDir("badcam");
  const std::string good = geom::cameraToJson(sampleCamera(false)).dump();
  auto withField = [&](const char* key, nlohmann::json value) {
    auto j = nlohmann::json::parse(good);
    if (value.is_null())
      j.erase(key);
    else
      j[key] = value;
    return j.dump();
  };
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{not json", "not valid JSON"},
      {"[1, 2]", "JSON object"},
      {withField("K", nullptr), "no \"K\""},
      {withField("t", nlohmann::json::array({1, 2})), "\"t\""},
      {withField("width", 0), "width"},
      {withField("height", -5), "height"},
      {withField("width", 1.5), "integer"},
      {withField("R", nlohmann::json::array({{1, 0, 0}, {0, 2, 0}, {0, 0, 1}})), "orthonormal"},
      {withField("R", nlohmann::json::array({{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}})), "reflection"},
      {withField("K", nlohmann::json::array({{-5, 0, 1}, {0, 5, 1}, {0, 0, 1}})), "positive"},
      {withField("orthographic", "yes"), "orthographic"},
  };
  int i = 0;
  for (const auto& [text, expect] : cases) {
    const auto path = dir / ("bad" + std::to_string(i++) + ".json");
    writeBytes(path, text);
    CAPTURE(text);
    const std::string msg = messageOf([&] { (void)geom::readCamera(path); });
    CHECK(msg.find(expect) != std::string::npos);
    CHECK(msg.find(path.string()) != std::string::npos);
  }
  CHECK_THROWS_AS(geom::readCamera(dir / "missing.json"), InvalidInput);
  geom::Camera bad = sampleCamera(false);
  bad.width = 0;
  CHECK_THROWS_AS(geom::writeCamera(dir / "out.json", bad), InvalidInput);
  CHECK_FALSE(fs::exists(dir / "out.json"));
}

}  // namespace retex::test
