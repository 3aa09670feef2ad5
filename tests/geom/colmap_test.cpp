// COLMAP text models as cameras (lib/geom/colmap.h): every supported model's K, the
// quaternion -> R conversion checked against an independent quaternion rotation, the
// choice of the image, and every malformed file (InvalidInput naming the file).
#include <cmath>
#include <string>

#include <opencv2/calib3d.hpp>

#include "core/error.h"
#include "geom/colmap.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

using geom::ColmapImage;

const char* kCameras =
    "# Camera list with one line of data per camera:\n"
    "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
    "1 SIMPLE_PINHOLE 640 480 500 320 240\n"
    "2 PINHOLE 320 200 300 310 160.5 99.5\n"
    "3 SIMPLE_RADIAL 100 80 90 50 40 0.01\n"
    "4 RADIAL 100 80 90 50 40 0 0\n"
    "5 OPENCV 64 48 60 61 32 24 0 0 0 0\n"
    "6 FULL_OPENCV 64 48 60 61 32 24 0 0 0 0 0 0 0 0\n"
    "7 OPENCV_FISHEYE 64 48 60 61 32 24 0 0 0 0\n";

const char* kImages =
    "# Image list with two lines of data per image:\n"
    "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
    "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
    "1 0.9238795325112867 0 0.3826834323650898 0 0.1 -0.2 4.5 1 frames/a.jpg\n"
    "10.5 20.25 7 30 40 -1\n"
    "2 1 0 0 0 0 0 3 2 b.png\n"
    "\n"
    "3 0.5 0.5 0.5 0.5 1 2 3 7 fish.jpg\n"
    "\n";

// v rotated by the unit quaternion q = (w, x, y, z): q v q*, by Hamilton products.
cv::Vec3d rotateByQuaternion(const cv::Vec4d& q, const cv::Vec3d& v) {
  auto mul = [](const cv::Vec4d& a, const cv::Vec4d& b) {
    return cv::Vec4d(a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                     a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                     a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                     a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]);
  };
  const cv::Vec4d r = mul(mul(q, {0, v[0], v[1], v[2]}), {q[0], -q[1], -q[2], -q[3]});
  return {r[1], r[2], r[3]};
}

// Expects InvalidInput naming `subject` whose message holds `needle`.
template <typename Fn>
void requireRejected(Fn&& fn, const std::string& subject, const std::string& needle) {
  try {
    fn();
    FAIL("accepted");
  } catch (const InvalidInput& e) {
    INFO(e.what());
    CHECK(e.subject() == subject);
    CHECK(std::string(e.what()).find(needle) != std::string::npos);
  }
}

}  // namespace

TEST_CASE("COLMAP cameras.txt: every pinhole-like model's K", "[geom][colmap]") {
  const auto cams = geom::parseColmapCameras(kCameras, "cameras.txt");
  REQUIRE(cams.size() == 7);
  CHECK(cams.at(1).model == "SIMPLE_PINHOLE");
  CHECK(cams.at(2).params.size() == 4);
  struct Expect {
    long camera;
    double fx, fy, cx, cy;
    int w, h;
  };
  for (const Expect& e : {Expect{1, 500, 500, 320, 240, 640, 480}, Expect{2, 300, 310, 160.5, 99.5, 320, 200},
                          Expect{3, 90, 90, 50, 40, 100, 80}, Expect{4, 90, 90, 50, 40, 100, 80},
                          Expect{5, 60, 61, 32, 24, 64, 48}, Expect{6, 60, 61, 32, 24, 64, 48}}) {
    CAPTURE(e.camera);
    ColmapImage im;
    im.camera_id = e.camera;
    im.name = "x.jpg";
    const geom::Camera c = geom::colmapCamera(cams, im, "cameras.txt");
    CHECK(c.width == e.w);
    CHECK(c.height == e.h);
    CHECK(c.K(0, 0) == e.fx);
    CHECK(c.K(1, 1) == e.fy);
    CHECK(c.K(0, 2) == e.cx);
    CHECK(c.K(1, 2) == e.cy);
    CHECK(c.K(0, 1) == 0);
    CHECK_FALSE(c.orthographic);
  }
  // Fisheye models are refused (a pinhole is no approximation of them).
  ColmapImage fish;
  fish.camera_id = 7;
  requireRejected([&] { geom::colmapCamera(cams, fish, "cameras.txt"); }, "cameras.txt", "OPENCV_FISHEYE");
}

TEST_CASE("COLMAP images.txt: world-to-camera quaternion and translation as the retex camera", "[geom][colmap]") {
  const auto images = geom::parseColmapImages(kImages, "images.txt");
  REQUIRE(images.size() == 3);
  CHECK(images[0].name == "frames/a.jpg");
  CHECK(images[1].name == "b.png");
  CHECK(images[2].camera_id == 7);
  const auto cams = geom::parseColmapCameras(kCameras, "cameras.txt");
  const geom::Camera c = geom::colmapCamera(cams, images[0], "cameras.txt");
  // 45 degrees about y.
  cv::Matx33d expected;
  cv::Rodrigues(cv::Vec3d(0, M_PI / 4, 0), expected);
  for (int i = 0; i < 9; ++i) CHECK(std::abs(c.R.val[i] - expected.val[i]) < 1e-9);
  CHECK(c.t == cv::Vec3d(0.1, -0.2, 4.5));
  // COLMAP's projection: x = q X q* + t, (u, v) = (f x/z + cx, f y/z + cy) -- the same pixel.
  const cv::Vec3d X(0.3, -0.4, 0.5);
  const cv::Vec3d x = rotateByQuaternion(images[0].q, X) + images[0].t;
  const cv::Vec3d uvz = c.project(X);
  CHECK(std::abs(uvz[0] - (500 * x[0] / x[2] + 320)) < 1e-9);
  CHECK(std::abs(uvz[1] - (500 * x[1] / x[2] + 240)) < 1e-9);
  CHECK(std::abs(uvz[2] - x[2]) < 1e-12);
  // A quaternion written unnormalized is normalized.
  ColmapImage scaled = images[0];
  scaled.q *= 2.0;
  const geom::Camera s = geom::colmapCamera(cams, scaled, "cameras.txt");
  for (int i = 0; i < 9; ++i) CHECK(std::abs(s.R.val[i] - c.R.val[i]) < 1e-12);
}

TEST_CASE("COLMAP models: the image chosen from a folder, images.txt or cameras.txt, by name or #NAME",
          "[geom][colmap]") {
  const fs::path dir = freshTempDir("colmap_model");
  const fs::path sparse = dir / "sparse";
  fs::create_directories(sparse);
  writeBytes(sparse / "cameras.txt", kCameras);
  writeBytes(sparse / "images.txt", kImages);
  writeBytes(dir / "cam#1.json", "{}");

  auto src = geom::colmapSource(sparse.string(), "b.png", "--camera");
  REQUIRE(src);
  CHECK(src->cameras == sparse / "cameras.txt");
  CHECK(src->images == sparse / "images.txt");
  CHECK(geom::readColmapCamera(*src).K(0, 0) == 300);
  src = geom::colmapSource((sparse / "images.txt").string() + "#frames/a.jpg", "", "--camera");
  REQUIRE(src);
  CHECK(src->image == "frames/a.jpg");
  CHECK(geom::readColmapCamera(*src).K(0, 0) == 500);
  src = geom::colmapSource((sparse / "cameras.txt").string() + "#a.jpg", "", "--camera");  // a name without folders
  REQUIRE(src);
  CHECK(src->images == sparse / "images.txt");
  CHECK(geom::readColmapCamera(*src).width == 640);
  // Camera JSON files (also one with '#' in its name) are not COLMAP models.
  CHECK_FALSE(geom::colmapSource((dir / "camera.json").string(), "", "--camera"));
  CHECK_FALSE(geom::colmapSource((dir / "cam#1.json").string(), "", "--camera"));

  const std::string images = (sparse / "images.txt").string();
  requireRejected([&] { geom::colmapSource(sparse.string() + "#b.png", "b.png", "--camera"); }, "--camera-image",
                  "chosen twice");
  requireRejected([&] { geom::readColmapCamera(*geom::colmapSource(sparse.string(), "", "--camera")); }, images,
                  "3 images (frames/a.jpg, b.png, fish.jpg): choose one with --camera-image");
  requireRejected([&] { geom::readColmapCamera(*geom::colmapSource(sparse.string(), "c.jpg", "--camera")); }, images,
                  "no image named 'c.jpg'");
  requireRejected([&] { geom::readColmapCamera(*geom::colmapSource(sparse.string(), "fish.jpg", "--camera")); },
                  (sparse / "cameras.txt").string(), "fisheye");
  // One image: no name needed.
  const fs::path one = dir / "one";
  fs::create_directories(one);
  writeBytes(one / "cameras.txt", kCameras);
  writeBytes(one / "images.txt", "2 1 0 0 0 0 0 3 2 b.png\n\n");
  CHECK(geom::readColmapCamera(*geom::colmapSource(one.string(), "", "--camera")).height == 200);
  // Missing files are named.
  const fs::path lonely = dir / "lonely";
  fs::create_directories(lonely);
  writeBytes(lonely / "images.txt", "2 1 0 0 0 0 0 3 2 b.png\n\n");
  requireRejected([&] { geom::readColmapCamera(*geom::colmapSource(lonely.string(), "", "--camera")); },
                  (lonely / "cameras.txt").string(), "does not exist");
  const fs::path half = dir / "half";
  fs::create_directories(half);
  writeBytes(half / "cameras.txt", kCameras);
  requireRejected([&] { geom::readColmapCamera(*geom::colmapSource(half.string(), "", "--camera")); },
                  (half / "images.txt").string(), "does not exist");
  requireRejected([&] { geom::readColmapCamera(*geom::colmapSource((dir / "no" / "images.txt").string(), "", "--camera")); },
                  (dir / "no" / "images.txt").string(), "does not exist");
}

TEST_CASE("COLMAP files that are corrupt or truncated are rejected naming the file and line", "[geom][colmap]") {
  struct Case {
    std::string text, needle;
  };
  const std::vector<Case> cameras = {
      {"1 PINHOLE 640 480 500 500 320\n", "has 4 parameters, got 3"},
      {"1 PINHOLE 640 480 500 500 320 240 7\n", "has 4 parameters, got 5"},
      {"1 PINHOLE 640\n", "line 1: expected CAMERA_ID MODEL WIDTH HEIGHT"},
      {"1 WEIRD 640 480 1 2 3\n", "unknown camera model 'WEIRD'"},
      {"x PINHOLE 640 480 500 500 320 240\n", "CAMERA_ID must be an integer"},
      {"# c\n1 PINHOLE 640 480 500 abc 320 240\n", "line 2: parameter 2 must be a finite number, got 'abc'"},
      {"1 PINHOLE 640 480 500 nan 320 240\n", "finite"},
      {"1 PINHOLE 0 480 500 500 320 240\n", "outside 1..16384"},
      {"1 PINHOLE 1048576 480 500 500 320 240\n", "outside 1..16384"},
      {"1 SIMPLE_PINHOLE 64 48 50 32 24\n1 SIMPLE_PINHOLE 64 48 50 32 24\n", "camera 1 is defined twice"},
  };
  for (const auto& c : cameras) {
    CAPTURE(c.text);
    requireRejected([&] { geom::parseColmapCameras(c.text, "cameras.txt"); }, "cameras.txt", c.needle);
  }
  const std::vector<Case> images = {
      {"1 1 0 0 0 0 0 3 1\n\n", "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, got 9 fields"},
      {"1 1 0 0 0 0 0 3 1 a.jpg\n", "line 1: image 1 has no 2D-points line after it (the file is truncated)"},
      {"1 1 0 0 0 0 0 3 1 a.jpg\n1 2\n", "line 2: the 2D points of image 1 must be X Y POINT3D_ID triples"},
      {"1 1 0 0 0 0 0 3 1 a.jpg\n1 2 x\n", "POINT3D_ID must be an integer"},
      {"1 1 0 0 0 0 0 3 1 a.jpg\n\n1 1 0 0 0 0 0 3 1 b.jpg\n\n", "image 1 is listed twice"},
      {"1 1 0 0 0 0 0 inf 1 a.jpg\n\n", "TZ must be a finite number"},
      {"1 1 0 0 0 0 0 3 1 a.jpg\n1 1 0 0 0 0 0 3 1 b.jpg\n\n", "must be X Y POINT3D_ID triples"},  // a lost points line
      {"1 1 0 0 0 0 0 3 1 \xe9.jpg\n\n", "not UTF-8"},
  };
  for (const auto& c : images) {
    CAPTURE(c.text);
    requireRejected([&] { geom::parseColmapImages(c.text, "images.txt"); }, "images.txt", c.needle);
  }
  const auto cams = geom::parseColmapCameras("1 SIMPLE_PINHOLE 64 48 50 32 24\n", "cameras.txt");
  const auto zero = geom::parseColmapImages("1 0 0 0 0 0 0 3 1 a.jpg\n\n", "images.txt");
  requireRejected([&] { geom::colmapCamera(cams, zero[0], "images.txt"); }, "images.txt", "quaternion is zero");
  const auto other = geom::parseColmapImages("1 1 0 0 0 0 0 3 9 a.jpg\n\n", "images.txt");
  requireRejected([&] { geom::colmapCamera(cams, other[0], "images.txt"); }, "images.txt", "camera 9");
  // CRLF line ends, blank lines between entries and names with spaces are fine.
  const auto crlf = geom::parseColmapImages("# x\r\n\r\n1 1 0 0 0 0 0 3 1 my photo.jpg \r\n\r\n", "images.txt");
  REQUIRE(crlf.size() == 1);
  CHECK(crlf[0].name == "my photo.jpg");
}

}  // namespace retex::test
