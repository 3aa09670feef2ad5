// End-to-end tests of `retex retexture image`: a mask run with --save-uv and
// --keep-intermediates, re-applying a texture through --uv, --rect (GrabCut), --normals
// (X,Y,Z and R,G,B EXRs), --occlusion (virtual points, §5.1) on a pleated sheet, --help, and
// every bad input (exit 2, message, nothing written).
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_support.h"
#include "io/exr.h"
#include "io/image.h"
#include "scenes.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// A 128x96 weakly textured cylinder scene written as photo.png, mask.png, texture.png,
// other.png and normals.exr (true normals, X,Y,Z) into `dir`.
Scene writeScene(const fs::path& dir) {
  SceneSpec spec = weaklyTextured(SceneSpec{});
  spec.width = 128;
  spec.height = 96;
  spec.radius = 55;
  spec.roi_margin = 6;
  const Scene sc = renderScene(spec);
  io::writeImage(dir / "photo.png", sc.image);
  io::writeImage(dir / "mask.png", sc.roi);
  io::writeImage(dir / "texture.png", stripeTexture());
  cv::Mat other(40, 40, CV_32FC3, cv::Scalar(0.1, 0.7, 0.3));
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x)
      if ((x / 5 + y / 5) % 2) other.at<cv::Vec3f>(y, x) = cv::Vec3f(0.9f, 0.9f, 0.1f);
  io::writeImage(dir / "other.png", other);
  io::writeExr(dir / "normals.exr", sc.normals, {"X", "Y", "Z"});
  return sc;
}

const std::string kBase = "retexture image --image photo.png --texture texture.png --quiet ";

}  // namespace

TEST_CASE("retexture image: mask run, saved UV field, intermediates, and re-application through --uv",
          "[cli][retexture]") {
  const fs::path dir = freshTempDir("retexture_cli");
  const Scene sc = writeScene(dir);
  auto r = retexIn(dir, kBase + "--mask mask.png --save-uv uv.exr --keep-intermediates work -o out.png --json");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["uv_source"] == "computed");
  CHECK(j["parameterize"]["flipped_triangles"] == 0);
  CHECK(j["quality"]["coverage"].get<double>() > 0.95);
  CHECK(j["mesh"]["triangles"].get<int>() > 20);

  const cv::Mat photo = io::readImage(dir / "photo.png");
  const cv::Mat out = io::readImage(dir / "out.png");
  REQUIRE(out.size() == photo.size());
  // Outside the ROI the photo is untouched; inside it changed.
  double outside = 0, inside = 0;
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const double d = cv::norm(out.at<cv::Vec3f>(y, x) - photo.at<cv::Vec3f>(y, x));
      (sc.roi.at<unsigned char>(y, x) ? inside : outside) += d;
    }
  CHECK(outside == 0);
  CHECK(inside / cv::countNonZero(sc.roi) > 0.05);

  // The field: channels u, v; NaN outside the ROI, finite on > 95% of it, u along columns.
  const io::ExrImage uv = io::readExr(dir / "uv.exr");
  CHECK(std::set<std::string>(uv.channels.begin(), uv.channels.end()) == std::set<std::string>{"u", "v"});
  const cv::Mat u = uv.channel("u"), v = uv.channel("v");
  int finite = 0, nan_outside = 0, outside_n = 0;
  for (int y = 0; y < u.rows; ++y)
    for (int x = 0; x < u.cols; ++x) {
      const bool ok = std::isfinite(u.at<float>(y, x)) && std::isfinite(v.at<float>(y, x));
      if (sc.roi.at<unsigned char>(y, x))
        finite += ok;
      else {
        ++outside_n;
        nan_outside += !ok;
      }
    }
  CHECK(nan_outside == outside_n);
  CHECK(double(finite) / cv::countNonZero(sc.roi) > 0.95);
  CHECK(u.at<float>(48, 70) > u.at<float>(48, 60));  // grows rightwards
  CHECK(v.at<float>(60, 64) > v.at<float>(40, 64));  // grows downwards

  for (const char* f : {"roi.png", "mesh_overlay.png", "mesh_texture_space.png", "normals.exr", "normals.png", "uv.exr",
                        "summary.json"})
    CHECK(fs::exists(dir / "work" / f));
  CHECK(hiddenFiles(dir).empty());

  // The same texture through the saved field gives the same image; another texture another one.
  auto again = retexIn(dir, kBase + "--uv uv.exr -o again.png --json");
  INFO(again.err);
  REQUIRE(again.exit_code == 0);
  const nlohmann::json ja = parseJson(again.out);
  CHECK(ja["uv_source"] == "uv.exr");
  CHECK(!ja.contains("mesh"));
  CHECK(cv::norm(io::readImage(dir / "again.png"), out, cv::NORM_INF) == 0);
  auto other = retexIn(dir, "retexture image --image photo.png --texture other.png --uv uv.exr --texture-scale 2 "
                            "--luminance-mix 0.5 --quiet -o other_out.png");
  REQUIRE(other.exit_code == 0);
  CHECK(cv::norm(io::readImage(dir / "other_out.png"), out, cv::NORM_INF) > 0.1);
}

TEST_CASE("retexture image: --rect through GrabCut and --normals as X,Y,Z or R,G,B", "[cli][retexture]") {
  const fs::path dir = freshTempDir("retexture_cli_rect");
  const Scene sc = writeScene(dir);
  auto r = retexIn(dir, kBase + "--rect 4,4,120,88 --keep-intermediates work -o rect.png --json");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const cv::Mat roi = io::readMask(dir / "work" / "roi.png");
  // GrabCut recovers the cylinder: intersection over union with the true ROI.
  const double inter = cv::countNonZero(roi & sc.roi), uni = cv::countNonZero(roi | sc.roi);
  CHECK(inter / uni > 0.8);

  // Scribbles: red across the cylinder, blue along the image border (background).
  cv::Mat scrib(sc.roi.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  cv::line(scrib, cv::Point(20, 48), cv::Point(108, 48), cv::Scalar(1, 0, 0), 3);
  cv::line(scrib, cv::Point(64, 10), cv::Point(64, 86), cv::Scalar(1, 0, 0), 3);
  cv::rectangle(scrib, cv::Rect(0, 0, 128, 3), cv::Scalar(0, 0, 1), cv::FILLED);
  cv::rectangle(scrib, cv::Rect(0, 93, 128, 3), cv::Scalar(0, 0, 1), cv::FILLED);
  cv::rectangle(scrib, cv::Rect(0, 0, 4, 96), cv::Scalar(0, 0, 1), cv::FILLED);
  cv::rectangle(scrib, cv::Rect(124, 0, 4, 96), cv::Scalar(0, 0, 1), cv::FILLED);
  io::writeImage(dir / "scribbles.png", scrib);
  auto s = retexIn(dir, kBase + "--scribbles scribbles.png --keep-intermediates work_s -o s.png");
  INFO(s.err);
  REQUIRE(s.exit_code == 0);
  const cv::Mat sroi = io::readMask(dir / "work_s" / "roi.png");
  CHECK(double(cv::countNonZero(sroi & sc.roi)) / cv::countNonZero(sroi | sc.roi) > 0.8);

  auto n = retexIn(dir, kBase + "--mask mask.png --normals normals.exr -o n.png --json");
  INFO(n.err);
  REQUIRE(n.exit_code == 0);
  CHECK(parseJson(n.out)["normals"] == "normals.exr");
  std::vector<cv::Mat> planes;
  cv::split(sc.normals, planes);
  cv::Mat rgb;
  cv::merge(planes, rgb);
  io::writeExr(dir / "normals_rgb.exr", rgb, {"R", "G", "B"});
  auto n2 = retexIn(dir, kBase + "--mask mask.png --normals normals_rgb.exr -o n2.png");
  INFO(n2.err);
  REQUIRE(n2.exit_code == 0);
  CHECK(cv::norm(io::readImage(dir / "n.png"), io::readImage(dir / "n2.png"), cv::NORM_INF) == 0);
}

TEST_CASE("retexture image --occlusion: the field jumps by the virtual distance across the boundary",
          "[cli][retexture]") {
  const fs::path dir = freshTempDir("retexture_cli_occlusion");
  SceneSpec spec;
  spec.kind = SurfaceKind::Pleat;
  spec.width = 128;
  spec.height = 96;
  spec.roi_margin = 6;
  spec.light = cv::normalize(cv::Vec3d(0.3, -0.4, -1));
  spec.ambient = 0.1;
  const Scene sc = renderScene(spec);
  io::writeImage(dir / "photo.png", sc.image);
  io::writeImage(dir / "mask.png", sc.roi);
  io::writeImage(dir / "texture.png", stripeTexture());
  io::writeExr(dir / "normals.exr", sc.normals, {"X", "Y", "Z"});
  const double hidden = pleatHiddenLength(spec);                // 56.5 px
  const double crease = (spec.width - 1) / 2.0 + spec.pleat_crease;  // image column of the crease (53.5)
  // |field(x = crease + 4.5) - field(x = crease - 4.5)| averaged over the middle rows.
  auto step = [&](const std::string& uv_file) {
    const io::ExrImage uv = io::readExr(dir / uv_file);
    const cv::Mat u = uv.channel("u"), v = uv.channel("v");
    const int xl = int(crease - 4.5), xr = int(crease + 4.5 + 0.5);
    double sum = 0;
    int n = 0;
    for (int y = 20; y < 76; ++y, ++n)
      sum += std::hypot(u.at<float>(y, xr) - u.at<float>(y, xl), v.at<float>(y, xr) - v.at<float>(y, xl));
    return sum / n;
  };
  const double continuous = 9.0 / std::cos(spec.pleat_tilt_deg * CV_PI / 180);  // 9 px of tilted surface
  const std::string base = "retexture image --image photo.png --texture texture.png --mask mask.png "
                           "--normals normals.exr --quiet ";
  auto plain = retexIn(dir, base + "--save-uv plain.exr -o plain.png");
  INFO(plain.err);
  REQUIRE(plain.exit_code == 0);
  const std::string occlusion = fmt::format("{},-10,{},110:{}", crease, crease, hidden);
  auto r = retexIn(dir, base + "--occlusion " + occlusion + " --save-uv cut.exr --keep-intermediates work -o cut.png --json");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["parameterize"]["flipped_triangles"] == 0);
  CHECK(j["parameterize"]["occlusions"] == 1);
  CHECK(j["parameterize"]["virtual_points"].get<int>() >= 8);
  CHECK(std::abs(j["parameterize"]["mean_virtual_gap"].get<double>() - hidden) < 0.02 * hidden);
  CHECK(j["quality"]["coverage"].get<double>() > 0.95);
  CHECK(fs::exists(dir / "work" / "mesh_texture_space.png"));
  const double with = step("cut.exr"), without = step("plain.exr");
  CAPTURE(hidden, continuous, with, without);
  CHECK(std::abs(with - (hidden + continuous)) < 0.05 * hidden);
  CHECK(std::abs(without - continuous) < 0.1 * hidden);
  // Two boundaries in one run (the flag repeats); the second one cuts the lower half only.
  auto two = retexIn(dir, base + "--occlusion " + occlusion + " --occlusion 90,110,90,60:10 -o two.png --json");
  INFO(two.err);
  REQUIRE(two.exit_code == 0);
  CHECK(parseJson(two.out)["parameterize"]["occlusions"] == 2);
  CHECK(parseJson(two.out)["parameterize"]["flipped_triangles"] == 0);
}

TEST_CASE("retexture image --quad: the plane's homography over the quad or a mask, and its figures in --json",
          "[cli][retexture]") {
  const fs::path dir = freshTempDir("retexture_cli_quad");
  writeScene(dir);
  // A trapezoid receding upward: its top edge shorter than its bottom edge.
  const std::string quad = "--quad 40,20,88,20,118,80,10,80 ";
  auto r = retexIn(dir, kBase + quad + "--save-uv quad.exr --keep-intermediates work -o quad.png --json");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["normals"] == "plane");
  CHECK(j["poisson"]["solver"] == "homography");
  CHECK(j["parameterize"]["flipped_triangles"] == 0);
  CHECK(j["plane"]["focal_source"] == "default");  // the top and bottom edges are parallel
  CHECK(j["plane"]["aspect_source"] == "view");
  CHECK(j["plane"]["tilt_deg"].get<double>() > 10);
  CHECK(j["quality"]["coverage"].get<double>() > 0.99);
  CHECK(fs::exists(dir / "quad.png"));
  CHECK(fs::exists(dir / "work" / "mesh_texture_space.png"));
  // The quad's corners get the rectangle's corners; the far (top) edge is stretched.
  const io::ExrImage uv = io::readExr(dir / "quad.exr");
  const cv::Mat u = uv.channel("u"), v = uv.channel("v");
  const double w = j["plane"]["texture_size"][0].get<double>(), h = j["plane"]["texture_size"][1].get<double>();
  CHECK(u.at<float>(20, 40) == Approx(0).margin(1e-3));
  CHECK(v.at<float>(20, 40) == Approx(0).margin(1e-3));
  CHECK(u.at<float>(80, 118) == Approx(w).epsilon(1e-4));
  CHECK(v.at<float>(80, 118) == Approx(h).epsilon(1e-4));
  CHECK(u.at<float>(20, 88) == Approx(w).epsilon(1e-4));
  CHECK(std::isnan(u.at<float>(5, 5)));  // outside the quad: not the region
  // --quad-aspect and --focal are used as given; with --mask the plane covers the mask.
  auto g = retexIn(dir, kBase + quad + "--quad-aspect 4:3 --focal 150 --mask mask.png -o g.png --json");
  INFO(g.err);
  REQUIRE(g.exit_code == 0);
  const nlohmann::json jg = parseJson(g.out);
  CHECK(jg["plane"]["aspect"].get<double>() == Approx(4.0 / 3.0));
  CHECK(jg["plane"]["aspect_source"] == "given");
  CHECK(jg["plane"]["focal"].get<double>() == Approx(150));
  CHECK(jg["plane"]["focal_source"] == "given");
  CHECK(jg["quality"]["coverage"].get<double>() > 0.95);
}

TEST_CASE("retexture image --help shows the flags and an example", "[cli][retexture]") {
  auto r = retex("retexture image --help");
  CHECK(r.exit_code == 0);
  for (const char* s : {"--mask", "--rect", "--texture", "--normals", "--texture-scale", "--luminance-mix", "--save-uv",
                        "--uv", "--keep-intermediates", "--occlusion", "--quad", "--quad-aspect", "--focal", "Example:"})
    CHECK(r.out.find(s) != std::string::npos);
}

TEST_CASE("retexture image: bad input exits 2 with the flag named and writes nothing", "[cli][retexture]") {
  const fs::path dir = freshTempDir("retexture_cli_bad");
  const Scene sc = writeScene(dir);
  // Bad inputs next to the good ones.
  io::writeImage(dir / "empty_mask.png", cv::Mat(sc.roi.size(), CV_8UC1, cv::Scalar(0)));
  io::writeImage(dir / "small_mask.png", cv::Mat(40, 30, CV_8UC1, cv::Scalar(255)));
  cv::Mat line(sc.roi.size(), CV_8UC1, cv::Scalar(0));
  line.row(40).colRange(10, 110).setTo(255);  // 100 pixels, one pixel thin: no triangle fits
  io::writeImage(dir / "line_mask.png", line);
  writeBytes(dir / "broken.png", "this is not a PNG");
  cv::Mat nan_normals = sc.normals.clone();
  nan_normals.at<cv::Vec3f>(48, 64) = cv::Vec3f(NAN, 0, -1);
  io::writeExr(dir / "nan_normals.exr", nan_normals, {"X", "Y", "Z"});
  const std::set<std::string> before = listDir(dir);

  struct Case {
    std::string args, subject, needle;
  };
  const std::vector<Case> cases = {
      {"--image photo.png --texture texture.png --mask empty_mask.png -o o.png", "--mask", "mask is empty"},
      {"--image photo.png --texture texture.png --mask small_mask.png -o o.png", "--mask", "but the image is"},
      {"--image photo.png --texture broken.png --mask mask.png -o o.png", "--texture", "broken.png"},
      {"--image photo.png --texture missing.png --mask mask.png -o o.png", "--texture", "missing.png"},
      {"--image photo.png --texture texture.png --mask line_mask.png -o o.png", "--mask", "ROI too small to mesh"},
      {"--image photo.png --texture texture.png --mask mask.png --normals nan_normals.exr -o o.png", "--normals", "NaN"},
      {"--image photo.png --texture texture.png --mask mask.png --save-uv s.exr --uv s.exr -o o.png", "--save-uv",
       "at most one"},
      {"--image photo.png --texture texture.png -o o.png", "--mask", "--rect"},
      {"--image photo.png --texture texture.png --rect 0,0,0,0 -o o.png", "--rect", "not inside"},
      {"--image photo.png --texture texture.png --uv broken.png -o o.png", "--uv", "broken.png"},
      {"--image photo.png --texture texture.png --scribbles texture.png -o o.png", "--scribbles", "scribble"},
      {"--image photo.png --texture texture.png --mask mask.png --rect 1,1,20,20 -o o.png", "--mask", "at most one"},
      {"--image photo.png --texture texture.png --mask mask.png --luminance-mix 1.5 -o o.png", "--luminance-mix",
       "[0, 1]"},
      {"--image photo.png --texture texture.png --mask mask.png --occlusion 10,10,60,60 -o o.png", "--occlusion",
       "x1,y1,x2,y2"},
      {"--image photo.png --texture texture.png --mask mask.png --occlusion 10,10,60:5 -o o.png", "--occlusion",
       "at least two points"},
      {"--image photo.png --texture texture.png --mask mask.png --occlusion 10,10,a,60:5 -o o.png", "--occlusion",
       "x1,y1,x2,y2"},
      {"--image photo.png --texture texture.png --mask mask.png --occlusion 10,10,60,60:0 -o o.png", "--occlusion",
       "virtual distance"},
      {"--image photo.png --texture texture.png --mask mask.png --occlusion 10,10,60,60:-4 -o o.png", "--occlusion",
       "virtual distance"},
      {"--image photo.png --texture texture.png --mask mask.png --occlusion 10,10,60,60:nan -o o.png", "--occlusion",
       "x1,y1,x2,y2"},
      {"--image photo.png --texture texture.png --mask mask.png --occlusion 10,10,10,10:5 -o o.png", "--occlusion",
       "zero length"},
      {"--image photo.png --texture texture.png --mask mask.png --occlusion 500,500,600,600:5 -o o.png", "--occlusion",
       "does not cut the region"},
      {"--image photo.png --texture texture.png --uv uv_in.exr --occlusion 10,10,60,60:5 -o o.png", "--occlusion",
       "--occlusion applies only to a computed UV field (without --uv)"},
      {"--image photo.png --texture texture.png --quad 10,10,100,10,100,80 -o o.png", "--quad", "eight numbers"},
      {"--image photo.png --texture texture.png --quad 10,10,100,10,100,80,10,x -o o.png", "--quad", "x1,y1,x2,y2"},
      {"--image photo.png --texture texture.png --quad 10,10,100,70,100,10,10,80 -o o.png", "--quad", "not convex"},
      {"--image photo.png --texture texture.png --quad 10,10,20,20,30,30,40,40 -o o.png", "--quad", "area"},
      {"--image photo.png --texture texture.png --quad 10,10,100,10,100,80,10,80 --quad-aspect 0:3 -o o.png",
       "--quad-aspect", "W:H"},
      {"--image photo.png --texture texture.png --quad 10,10,100,10,100,80,10,80 --focal -3 -o o.png", "--focal",
       "focal length"},
      {"--image photo.png --texture texture.png --mask mask.png --focal 300 -o o.png", "--focal", "applies only to --quad"},
      {"--image photo.png --texture texture.png --quad 10,10,100,10,100,80,10,80 --light 0,0,-1 -o o.png", "--light",
       "--quad"},
      {"--image photo.png --texture texture.png --quad 10,10,100,10,100,80,10,80 --occlusion 10,10,60,60:5 -o o.png",
       "--quad", "exclude each other"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const bool has_uv = c.args.find(" --uv ") != std::string::npos;
    const auto r = retexIn(dir, "retexture image --quiet --keep-intermediates work " +
                                    std::string(has_uv ? "" : "--save-uv written.exr ") + c.args);
    requireBadInput(r, c.subject, c.needle);
    CHECK(listDir(dir) == before);
  }
}

}  // namespace retex::test
