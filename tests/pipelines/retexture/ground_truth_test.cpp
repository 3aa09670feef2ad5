// Ground truth (issue 6, item 9): analytic cylinder and folded-sheet renders with known
// texture coordinates and normals; the recovered field's mean error after the best
// similarity transform against the flat mapping's, coverage, and the SSIM of the
// retextured image against a render with the new texture.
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
