#include "pipelines/volume/ground_truth.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include <fmt/format.h>

#include "core/error.h"
#include "core/fs.h"
#include "core/rng.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/volume/examples.h"
#include "pipelines/volume/model.h"
#include "pipelines/volume/section.h"
#include "synth/metrics.h"

namespace retex::volume {

namespace {

std::string vec(const cv::Vec3d& v) { return fmt::format("<{:.9g}, {:.9g}, {:.9g}>", v[0], v[1], v[2]); }

// The reference pasted at a random offset (tiled) over a size x size square.
cv::Mat pasted(const cv::Mat& ref, int side, Rng& rng) {
  const int ox = rng.uniformInt(0, ref.cols - 1), oy = rng.uniformInt(0, ref.rows - 1);
  cv::Mat out(side, side, CV_32FC3);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) out.at<cv::Vec3f>(y, x) = ref.at<cv::Vec3f>((y + oy) % ref.rows, (x + ox) % ref.cols);
  return out;
}

// The reference pasted at a random offset and a random rotation (tiled, nearest pixel: no
// resampling blur) over a size x size square.
cv::Mat pastedRotated(const cv::Mat& ref, int side, Rng& rng) {
  const double a = rng.uniformDouble() * 2 * 3.14159265358979323846;
  const double ox = rng.uniformDouble() * ref.cols, oy = rng.uniformDouble() * ref.rows;
  const double c = std::cos(a), s = std::sin(a), h = 0.5 * side;
  cv::Mat out(side, side, CV_32FC3);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const double u = x + 0.5 - h, v = y + 0.5 - h;
      const int sx = int(std::floor(c * u - s * v + ox)), sy = int(std::floor(s * u + c * v + oy));
      out.at<cv::Vec3f>(y, x) = ref.at<cv::Vec3f>(((sy % ref.rows) + ref.rows) % ref.rows, ((sx % ref.cols) + ref.cols) % ref.cols);
    }
  return out;
}

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

bool povrayAvailable() { return std::system("povray -h >/dev/null 2>&1") == 0 || std::system("command -v povray >/dev/null 2>&1") == 0; }

cv::Mat renderPovSlice(const PovSolid& s, const fs::path& library, const cv::Vec3d& origin, const cv::Vec3d& ax,
                       const cv::Vec3d& ay, cv::Size size, const fs::path& work_dir) {
  RETEX_CHECK_ARG(size.width >= 1 && size.height >= 1 && size.width <= 4096 && size.height <= 4096, "size",
                  "slice size must be 1..4096, got {}x{}", size.width, size.height);
  fs::create_directories(work_dir);
  const cv::Vec3d right = ax * size.width, up = -ay * size.height;
  cv::Vec3d n = ax.cross(ay);
  n /= cv::norm(n);
  const cv::Vec3d centre = origin + 0.5 * right - 0.5 * up;
  const std::string pov = fmt::format(
      "#version 3.7;\nglobal_settings {{ assumed_gamma 1.0 }}\n#default {{ finish {{ ambient 1 diffuse 0 }} }}\n"
      "{}#include \"{}\"\n"
      "camera {{ orthographic location {} direction {} right {} up {} }}\n"
      "plane {{ {}, {:.9g} texture {{ {} scale {:.9g} rotate {} translate {} }} }}\n",
      s.extra_includes.empty() ? "" : fmt::format("#include \"{}\"\n", s.extra_includes), s.include,
      vec(centre - n), vec(n), vec(right), vec(up), vec(n), centre.dot(n), s.texture, s.scale, vec(s.rotate_deg),
      vec(s.translate));
  static int counter = 0;
  const std::string stem = fmt::format("slice_{}", counter++);
  const fs::path pov_file = work_dir / (stem + ".pov"), png = work_dir / (stem + ".png");
  writeFileAtomic(pov_file, pov);
  const std::string cmd =
      fmt::format("povray +L'{}' +I'{}' +O'{}' +W{} +H{} -A -D +FN -GA -V >'{}' 2>&1", library.string(),
                  pov_file.string(), png.string(), size.width, size.height, (work_dir / (stem + ".log")).string());
  RETEX_CHECK(std::system(cmd.c_str()) == 0 && fs::exists(png), "povray failed on {} (see {})", pov_file.string(),
              (work_dir / (stem + ".log")).string());
  io::ImageReadOptions ro;
  ro.channels = 3;
  cv::Mat img = io::readImage(png, ro);
  if (img.type() != CV_32FC3) img.convertTo(img, CV_32FC3, img.depth() == CV_8U ? 1.0 / 255 : 1.0 / 65535);
  return img;
}

void GroundTruthOptions::check() const {
  RETEX_CHECK_ARG(reference_side >= 32 && reference_side <= 512, "reference_side", "reference_side must be in [32, 512]");
  RETEX_CHECK_ARG(crop_side >= 32 && crop_side <= 512, "crop_side", "crop_side must be in [32, 512]");
  RETEX_CHECK_ARG(pixel_size >= 1.0 / 400 && pixel_size <= 1.0 / 150, "pixel_size", "pixel_size must be in [1/400, 1/150]");
  RETEX_CHECK_ARG(patch_size >= 3 && patch_size <= 15 && patch_size % 2 == 1, "patch_size", "patch_size must be odd, 3..15");
  RETEX_CHECK_ARG(std::isfinite(oriented_slant_deg) && oriented_slant_deg >= 10 && oriented_slant_deg <= 80,
                  "oriented_slant_deg", "oriented_slant_deg must be in [10, 80]");
  section.check();
}

GroundTruthResult runGroundTruth(cl::Context& ctx, const std::string& which, const fs::path& solid_dir,
                                 const fs::path& work_dir, std::uint64_t seed, const GroundTruthOptions& o) {
  o.check();
  RETEX_CHECK_ARG(which == "isotropic" || which == "layered" || which == "oriented", "which",
                  "unknown ground-truth case '{}' (isotropic, layered, oriented)", which);
  const bool layered = which == "layered", oriented = which == "oriented";
  fs::create_directories(work_dir);
  const double px = o.pixel_size;
  const auto t_start = std::chrono::steady_clock::now();
  PovSolid solid;
  io::VolumeModel m;
  io::VolumeRegion r;
  r.name = layered ? "wood" : oriented ? "grain" : "stone";
  r.mesh = r.name + ".obj";
  r.image = r.name + ".png";
  GroundTruthResult out;
  double cut_y;  // the cut plane y = cut_y (front view, horizontal stroke)
  geom::CutView view{0, 0};
  if (oriented) {
    // Wood along +Z with its rings' centre at (0, -2): across the model the rings are nearly
    // straight bands along X, a stationary cross-section.
    solid = {"povray_woods.inc", "T_Wood1", 1.0, {0, 0, 0}, "", {0, -2.0, 0}};
    io::writeMesh(work_dir / r.mesh, ellipsoidMesh({0, 0, 0}, {0.5, 0.5, 0.5}, 24, 32));
    const int n = o.reference_side;
    // The reference: the slice across the axis (the top face of §4.3).
    out.reference = renderPovSlice(solid, solid_dir, {-0.5 * n * px, 0.5 * n * px, 0.37}, {px, 0, 0}, {0, -px, 0}, {n, n},
                                   work_dir);
    r.type = io::VolumeTexture::Oriented;
    for (const cv::Vec3f& at : {cv::Vec3f(0.3f, 0, 0), cv::Vec3f(-0.3f, 0, 0), cv::Vec3f(0, 0.3f, 0), cv::Vec3f(0, -0.3f, 0),
                               cv::Vec3f(0, 0, 0.3f), cv::Vec3f(0, 0, -0.3f)})
      r.arrows.push_back({at, {0, 0, 1}});
    // The cut through the centre, the horizontal stroke seen from `slant` above: its plane holds
    // X and the view direction, at the slant to the axis.
    view = {0, o.oriented_slant_deg};
    cut_y = 0.0;
  } else if (!layered) {
    solid = {"povray_stones2.inc", "T_Stone25", 0.5, {0, 0, 0}, "colors.inc"};
    io::writeMesh(work_dir / r.mesh, ellipsoidMesh({0, 0, 0}, {0.5, 0.5, 0.5}, 24, 32));
    const int n = o.reference_side;
    out.reference = renderPovSlice(solid, solid_dir, {-0.5 * n * px, 0.5 * n * px, 0.37}, {px, 0, 0}, {0, -px, 0}, {n, n},
                                   work_dir);
    r.type = io::VolumeTexture::Isotropic;
    cut_y = -0.06;
  } else {
    solid = {"povray_woods.inc", "T_Wood1", 4.0, {90, 0, 0}, ""};
    io::writeMesh(work_dir / r.mesh, cylinderMesh(0.45, -0.5, 0.5, 64));
    // The slice through the axis (plane z = 0): columns along the axis, rows along the radius.
    const int w = o.reference_side, h = int(std::ceil(0.45 / px));
    out.reference = renderPovSlice(solid, solid_dir, {0, -0.5 * w * px, 0}, {0, px, 0}, {px, 0, 0}, {w, h}, work_dir);
    r.type = io::VolumeTexture::Layered;
    r.stroke0 = {{0, 0.5f}, {float(w), 0.5f}};
    r.stroke1 = {{0, float(h) - 0.5f}, {float(w), float(h) - 0.5f}};
    r.bound0.points = {{0, -0.5f, 0}, {0, 0.5f, 0}};
    r.bound1.surface = r.name;
    r.bound1.part = "side";
    cut_y = 0.0;
  }
  out.render_ms = msSince(t_start);
  io::writeImage(work_dir / r.image, out.reference);
  m.regions.push_back(r);
  const fs::path file = work_dir / "model.json";
  saveVolumeModel(file, m);
  const VolumeModelData d = loadVolumeModel(file);
  RETEX_CHECK(std::abs(d.to_unit.scale - 1.0) < 1e-6 && cv::norm(d.to_unit.translation) < 1e-6,
              "the ground-truth model must already fill the unit box");
  geom::CutOptions co;
  co.pixel_size = px;
  const double sy = 0.5 - cut_y / geom::kCutScreenSide;  // screen y down = -Y
  const VolumeCut cut = cutVolume(d, {{0.0, sy}, {1.0, sy}}, view, co);
  Rng rng(seed);
  const auto t_synth = std::chrono::steady_clock::now();
  const SectionResult sec = synthesizeSection(ctx, d, cut, o.section, rng);
  out.synth_ms = msSince(t_synth);
  // The compared square, centred on the model's axis (x = z = 0): depth 0 along the sweep, the
  // stroke's middle.
  const int c = o.crop_side;
  const int cx = int(std::lround(-cut.cut.depth_near / px)) - c / 2,
            cy = int(std::lround((geom::kCutScreenSide / 2) / px)) - c / 2;
  const cv::Rect crop(cx, cy, c, c);
  RETEX_CHECK(cv::countNonZero(cut.labels(crop) == 0) == c * c, "the compared square leaves the model");
  std::vector<cv::Mat> ch(4);
  cv::split(sec.image(crop), ch);
  cv::merge(std::vector<cv::Mat>{ch[0], ch[1], ch[2]}, out.synthesized);
  const cv::Vec3d o0 = cut.cut.point(cx, cy), ox = cut.cut.point(cx + 1, cy) - o0, oy = cut.cut.point(cx, cy + 1) - o0;
  const auto t_truth = std::chrono::steady_clock::now();
  out.truth = renderPovSlice(solid, solid_dir, o0, ox, oy, {c, c}, work_dir);
  out.render_ms += msSince(t_truth);
  Rng brng(seed ^ 0x5eed);
  out.baseline = oriented ? pastedRotated(out.reference, c, brng) : pasted(out.reference, c, brng);
  BdsOptions bo;
  bo.patch_size = o.patch_size;
  const auto t_bds = std::chrono::steady_clock::now();
  out.bds = bidirectionalSimilarity(ctx, out.synthesized, out.truth, bo).bds;
  out.baseline_bds = bidirectionalSimilarity(ctx, out.baseline, out.truth, bo).bds;
  out.bds_ms = msSince(t_bds);
  return out;
}

}  // namespace retex::volume
