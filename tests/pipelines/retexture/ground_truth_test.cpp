// Ground truth (issue 6, item 9): analytic cylinder and folded-sheet renders with known
// texture coordinates and normals; the recovered field's mean error after the best
// similarity transform against the flat mapping's, coverage, and the SSIM of the
// retextured image against a render with the new texture. A pleated sheet whose fold hides a
// known strip of surface: the field's jump across the crease with and without the
// virtual points of §5.1.
#include <iostream>

#include <catch2/catch.hpp>

#include "pipelines/retexture/retexture.h"
#include "scenes.h"
#include "support/cl_support.h"

namespace retex::test {

namespace {

struct Figures {
  double error = 0, flat_error = 0, mesh_only_error = 0, coverage = 0, ssim = 0, flat_ssim = 0;
};

// The render with the new texture placed as the recovered field places it: texture
// coordinates S^-1(true uv), S the similarity fitted from the field to the truth.
cv::Mat referenceRender(const Scene& sc, const Similarity& s, const cv::Mat& texture, double scale) {
  cv::Mat field(sc.roi.size(), CV_32FC2, cv::Scalar(NAN, NAN));
  for (int y = 0; y < sc.roi.rows; ++y)
    for (int x = 0; x < sc.roi.cols; ++x) {
      if (!sc.roi.at<unsigned char>(y, x)) continue;
      const cv::Vec2f t = sc.uv.at<cv::Vec2f>(y, x);
      const std::complex<double> z = (std::complex<double>(t[0], t[1]) - s.b) / s.a;
      field.at<cv::Vec2f>(y, x) = cv::Vec2f(float(z.real()), float(z.imag()));
    }
  cv::Mat valid;
  cv::Mat albedo = retexture::sampleTexture(texture, field, scale, &valid);
  cv::Mat out = sc.image.clone();
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x)
      if (valid.at<unsigned char>(y, x)) out.at<cv::Vec3f>(y, x) = albedo.at<cv::Vec3f>(y, x) * sc.shading.at<float>(y, x);
  return out;
}

Figures runScene(const std::string& label, const SceneSpec& spec, bool true_normals) {
  auto& ctx = testContext();
  const Scene sc = renderScene(spec);
  retexture::RetextureOptions opt;
  const retexture::UvFieldResult r =
      retexture::computeUvField(ctx, sc.image, sc.roi, true_normals ? sc.normals : cv::Mat(), opt);
  retexture::RetextureOptions mesh_only = opt;
  mesh_only.refine = false;
  const cv::Mat interp = retexture::interpolateMesh(r.mesh, r.mesh_uv, sc.roi.size());
  Figures f;
  const Similarity s = fitSimilarity(r.field, sc.uv, sc.roi);
  f.error = s.mean_error;
  f.flat_error = fitSimilarity(flatField(sc.roi), sc.uv, sc.roi).mean_error;
  f.mesh_only_error = fitSimilarity(interp, sc.uv, sc.roi).mean_error;
  f.coverage = r.coverage;
  const cv::Mat tex = stripeTexture();
  const double scale = 1.0;
  const cv::Mat ours = retexture::applyTexture(ctx, sc.image, r.field, tex, opt);
  f.ssim = meanSsim(ours, referenceRender(sc, s, tex, scale), sc.roi);
  const cv::Mat flat = flatField(sc.roi);
  const Similarity sf = fitSimilarity(flat, sc.uv, sc.roi);
  f.flat_ssim = meanSsim(retexture::applyTexture(ctx, sc.image, flat, tex, opt), referenceRender(sc, sf, tex, scale), sc.roi);
  std::cout << "[ground truth] " << label << (true_normals ? " true normals" : " shape-from-shading")
            << ": uv error " << f.error << " px (mesh only " << f.mesh_only_error << ", flat " << f.flat_error
            << ", ratio " << f.error / f.flat_error << "), coverage " << f.coverage << ", SSIM " << f.ssim
            << " (flat " << f.flat_ssim << "), vertices " << r.mesh.vertices.size() << ", Newton steps "
            << r.parameterize.iterations << ", flipped " << r.parameterize.flipped << ", solver " << r.poisson.solver
            << "\n";
  if (r.light) std::cout << "  light " << *r.light << " (true " << spec.light << ")\n";
  CAPTURE(label, f.error, f.flat_error, f.mesh_only_error, f.coverage, f.ssim, f.flat_ssim);
  CHECK(r.parameterize.flipped == 0);
  CHECK(f.coverage > 0.95);
  return f;
}

}  // namespace

TEST_CASE("ground truth: true normals give under half the flat mapping's texture-coordinate error", "[pipeline][retexture]") {
  SceneSpec cyl;
  cyl.light = cv::normalize(cv::Vec3d(0.3, -0.4, -1));
  cyl.ambient = 0.1;
  SceneSpec fold = cyl;
  fold.kind = SurfaceKind::Fold;
  SceneSpec cyl_rot = cyl;
  cyl_rot.rotation_deg = 25;
  cyl_rot.hole = true;
  SceneSpec fold_rot = fold;
  fold_rot.rotation_deg = -35;
  fold_rot.wavelength = 70;
  fold_rot.amplitude = 10;
  for (const auto& [label, spec] : {std::pair{"cylinder", cyl}, std::pair{"fold", fold},
                                    std::pair{"cylinder rotated 25 deg with a hole", cyl_rot},
                                    std::pair{"fold rotated -35 deg", fold_rot}}) {
    const Figures f = runScene(label, spec, true);
    CAPTURE(label);
    CHECK(f.error < 0.5 * f.flat_error);
  }
}

TEST_CASE("ground truth: shape-from-shading on weakly textured surfaces beats 0.9 of the flat mapping's error",
          "[pipeline][retexture]") {
  SceneSpec cyl = weaklyTextured(SceneSpec{});
  SceneSpec fold = cyl;
  fold.kind = SurfaceKind::Fold;
  SceneSpec cyl_rot = cyl;
  cyl_rot.rotation_deg = 30;
  SceneSpec fold_rot = fold;
  fold_rot.rotation_deg = 20;
  fold_rot.wavelength = 110;
  for (const auto& [label, spec] : {std::pair{"cylinder", cyl}, std::pair{"fold", fold},
                                    std::pair{"cylinder rotated 30 deg", cyl_rot},
                                    std::pair{"fold rotated 20 deg", fold_rot}}) {
    const Figures f = runScene(label, spec, false);
    CAPTURE(label);
    CHECK(f.error < 0.9 * f.flat_error);
  }
}

}  // namespace retex::test

namespace retex::test {

namespace {

struct Jump {
  double length = 0;      // mean |jump| of the field across the boundary (texture pixels)
  double across = 0;      // mean jump component along the field's direction across the boundary
  double along = 0;       // mean |jump component along the boundary's direction in the field|
  int samples = 0;
};

// The field's jump across the straight boundary a-b: at points every 4 px along it inside the
// ROI, u and v are fitted by a line in the signed distance over 4..20 px on each side and
// extrapolated to the boundary; the jump is right minus left. "across" and "along" split it
// by the field's own direction across the boundary (the left side's fitted slope).
Jump measureJump(const cv::Mat& field, const cv::Mat& roi, const std::vector<cv::Point2d>& line) {
  const cv::Point2d a = line.front(), b = line.back();
  const cv::Point2d t = (b - a) / cv::norm(b - a), nrm(-t.y, t.x);
  Jump j;
  const double reach = cv::norm(b - a);
  for (double s = 0; s <= reach; s += 4) {
    const cv::Point2d p = a + s * t;
    cv::Vec2d at[2], slope[2];
    bool ok = true;
    for (int side = 0; side < 2 && ok; ++side) {
      const double sign = side ? 1.0 : -1.0;
      double sd = 0, sdd = 0, su[2] = {0, 0}, sdu[2] = {0, 0};
      int count = 0;
      for (int d = 4; d <= 20; ++d) {
        const cv::Point2d q = p + sign * d * nrm;
        const int x = int(std::lround(q.x)), y = int(std::lround(q.y));
        if (x < 0 || y < 0 || x >= roi.cols || y >= roi.rows || !roi.at<unsigned char>(y, x)) {
          ok = false;
          break;
        }
        const cv::Vec2f f = field.at<cv::Vec2f>(y, x);
        if (!std::isfinite(f[0]) || !std::isfinite(f[1])) {
          ok = false;
          break;
        }
        const double dd = sign * d;
        sd += dd, sdd += dd * dd, ++count;
        for (int c = 0; c < 2; ++c) su[c] += f[c], sdu[c] += dd * f[c];
      }
      if (!ok) break;
      const double den = count * sdd - sd * sd;
      for (int c = 0; c < 2; ++c) {
        slope[side][c] = (count * sdu[c] - sd * su[c]) / den;
        at[side][c] = (su[c] - slope[side][c] * sd) / count;
      }
    }
    if (!ok) continue;
    const cv::Vec2d jump = at[1] - at[0];
    const cv::Vec2d dir = slope[0] / std::max(1e-12, cv::norm(slope[0]));
    j.length += cv::norm(jump);
    j.across += jump.dot(dir);
    j.along += std::abs(jump[0] * -dir[1] + jump[1] * dir[0]);
    ++j.samples;
  }
  if (j.samples) {
    j.length /= j.samples;
    j.across /= j.samples;
    j.along /= j.samples;
  }
  return j;
}

struct PleatRun {
  Jump jump, mesh_jump;
  double error = 0, flat_error = 0;
  int flipped = 0, virtual_points = 0;
  double coverage = 0;
};

// Retextures the pleat with true normals, with the occlusion `line` (none when empty) and
// virtual distance `distance`; the jump is measured across the true crease.
PleatRun runPleat(const std::string& label, const SceneSpec& spec, const std::vector<cv::Point2d>& line,
                  double distance) {
  auto& ctx = testContext();
  const Scene sc = renderScene(spec);
  retexture::RetextureOptions opt;
  const bool occlusion = !line.empty();
  if (occlusion) opt.parameterize.occlusions.push_back({line, distance});
  const retexture::UvFieldResult r = retexture::computeUvField(ctx, sc.image, sc.roi, sc.normals, opt);
  PleatRun p;
  p.jump = measureJump(r.field, sc.roi, pleatBoundary(spec));
  p.mesh_jump = measureJump(retexture::interpolateMesh(r.mesh, r.mesh_uv, sc.roi.size()), sc.roi, pleatBoundary(spec));
  p.error = fitSimilarity(r.field, sc.uv, sc.roi).mean_error;
  p.flat_error = fitSimilarity(flatField(sc.roi), sc.uv, sc.roi).mean_error;
  p.flipped = r.parameterize.flipped;
  p.virtual_points = r.virtual_points;
  p.coverage = r.coverage;
  std::cout << "[ground truth] pleat " << label << (occlusion ? " with" : " without")
            << " the occlusion: jump " << p.jump.length << " px (across " << p.jump.across << ", along "
            << p.jump.along << ", mesh only " << p.mesh_jump.length << ", " << p.jump.samples
            << " samples), uv error " << p.error << " px (flat " << p.flat_error << "), virtual points "
            << p.virtual_points << ", cut edges " << r.cut_edges << ", Newton steps " << r.parameterize.iterations
            << ", mean virtual gap " << r.parameterize.mean_virtual_gap << ", flipped " << p.flipped
            << ", coverage " << p.coverage << "\n";
  return p;
}

}  // namespace

TEST_CASE("ground truth: virtual points recover the surface length a pleat hides (§5.1)", "[pipeline][retexture]") {
  SceneSpec pleat;
  pleat.kind = SurfaceKind::Pleat;
  pleat.light = cv::normalize(cv::Vec3d(0.3, -0.4, -1));
  pleat.ambient = 0.1;
  SceneSpec pleat_rot = pleat;
  pleat_rot.rotation_deg = 20;
  pleat_rot.pleat_tilt_deg = -20;
  pleat_rot.pleat_back = 24;
  for (const auto& [label, spec] : {std::pair{"tilted 25 deg", pleat}, std::pair{"rotated 20 deg, tilted -20 deg", pleat_rot}}) {
    const double hidden = pleatHiddenLength(spec);
    const Scene sc = renderScene(spec);
    const Jump truth = measureJump(sc.uv, sc.roi, pleatBoundary(spec));
    std::cout << "[ground truth] pleat " << label << ": hidden length " << hidden << " px, true field's jump "
              << truth.length << " px\n";
    CAPTURE(label, hidden, truth.length);
    REQUIRE(truth.samples > 20);
    CHECK(std::abs(truth.length - hidden) < 0.01 * hidden);  // the measurement itself
    const PleatRun without = runPleat(label, spec, {}, 0);
    const PleatRun with = runPleat(label, spec, pleatBoundary(spec), hidden);
    CAPTURE(without.jump.length, with.jump.length, without.error, with.error);
    CHECK(with.flipped == 0);
    CHECK(without.flipped == 0);
    CHECK(with.coverage > 0.95);
    CHECK(with.virtual_points > 10);
    CHECK(std::abs(with.jump.length - hidden) < 0.05 * hidden);
    CHECK(with.jump.along < 0.05 * hidden);
    CHECK(without.jump.length < 0.05 * hidden);
    CHECK(with.error < 0.1 * without.error);
  }
  // A hand-drawn boundary: 1.5 px to the left of the crease and 1 degree askew.
  std::vector<cv::Point2d> drawn = pleatBoundary(pleat);
  const cv::Point2d mid = 0.5 * (drawn[0] + drawn[1]);
  for (auto& p : drawn) {
    const cv::Point2d d = p - mid;
    const double a = CV_PI / 180;
    p = mid + cv::Point2d(std::cos(a) * d.x - std::sin(a) * d.y, std::sin(a) * d.x + std::cos(a) * d.y) +
        cv::Point2d(-1.5, 0);
  }
  const double hidden = pleatHiddenLength(pleat);
  const PleatRun drawn_run = runPleat("hand-drawn boundary (1.5 px off, 1 deg askew)", pleat, drawn, hidden);
  CAPTURE(drawn_run.jump.length, drawn_run.error);
  CHECK(drawn_run.flipped == 0);
  CHECK(std::abs(drawn_run.jump.length - hidden) < 0.1 * hidden);
  // A virtual distance 20% short gives a jump 20% short: the gap is what the user says it is.
  const PleatRun short_run = runPleat("virtual distance 0.8 x hidden", pleat, pleatBoundary(pleat), 0.8 * hidden);
  CHECK(std::abs(short_run.jump.length - 0.8 * hidden) < 0.05 * hidden);
}

}  // namespace retex::test

namespace retex::test {

TEST_CASE("ground truth: shape-from-shading under a light from one side estimates the light and beats 0.6 of flat",
          "[pipeline][retexture]") {
  SceneSpec side = weaklyTextured(SceneSpec{});
  side.light = cv::normalize(cv::Vec3d(0.5, 0, -1));
  side.ambient = 0.05;
  SceneSpec rot = side;
  rot.rotation_deg = 30;
  rot.light = cv::normalize(cv::Vec3d(-0.6, -0.3, -1));
  for (const auto& [label, spec] : {std::pair{"cylinder lit from the right", side},
                                    std::pair{"cylinder rotated 30 deg lit from the upper left", rot}}) {
    const Figures f = runScene(label, spec, false);
    CAPTURE(label);
    CHECK(f.error < 0.6 * f.flat_error);
    // The light assumed from the camera (the estimate before issue 22): worse than flat.
    auto& ctx = testContext();
    const Scene sc = renderScene(spec);
    retexture::RetextureOptions fixed;
    fixed.shading.estimate_light = false;
    const retexture::UvFieldResult r = retexture::computeUvField(ctx, sc.image, sc.roi, cv::Mat(), fixed);
    const double head_on = fitSimilarity(r.field, sc.uv, sc.roi).mean_error;
    std::cout << "[ground truth] " << label << " with the light taken from the camera: uv error " << head_on
              << " px (ratio " << head_on / f.flat_error << ")\n";
    CHECK(head_on > f.flat_error);
  }
}

}  // namespace retex::test
