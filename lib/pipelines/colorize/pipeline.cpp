#include "pipelines/colorize/pipeline.h"

#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/summary.h"
#include "geom/raster.h"
#include "geom/textured.h"
#include "geom/textured_shape.h"
#include "io/image.h"
#include "vision/object_mask.h"

namespace retex::colorize {

void ColorizeOptions::check() const {
  RETEX_CHECK_ARG(std::isfinite(cv::norm(up)) && cv::norm(up) > 0, "up", "up must be a non-zero finite vector");
  view.check();
  RETEX_CHECK_ARG(second_opinion_degrees >= 0 && second_opinion_degrees <= 180, "second_opinion_degrees",
                  "second_opinion_degrees must be in [0, 180], got {}", second_opinion_degrees);
  RETEX_CHECK_ARG(background_tolerance > 0 && background_tolerance < 1, "background_tolerance",
                  "background_tolerance must be in (0, 1), got {}", background_tolerance);
  RETEX_CHECK_ARG(analysis_side >= 32 && analysis_side <= 2048, "analysis_side", "analysis_side must be in [32, 2048], got {}",
                  analysis_side);
  sdf.check();
  flatten.check();
  quadtree.check();
  isomap.check();
  regions.check();
  correspondence.check();
  views.check();
  projection.check();
  seams.check();
}

namespace {

cv::Mat toRgbFloat(const cv::Mat& in, cv::Mat* alpha) {
  RETEX_CHECK_INPUT(!in.empty(), "image", "image is empty");
  cv::Mat f;
  const double scale = in.depth() == CV_8U ? 1.0 / 255 : in.depth() == CV_16U ? 1.0 / 65535 : 1.0;
  in.convertTo(f, CV_32F, scale);
  std::vector<cv::Mat> ch;
  cv::split(f, ch);
  if (alpha) *alpha = ch.size() == 4 ? ch[3] : cv::Mat();
  if (ch.size() == 1) ch = {ch[0], ch[0], ch[0]};
  ch.resize(3);
  cv::Mat rgb;
  cv::merge(ch, rgb);
  return rgb;
}

}  // namespace

void checkColorizeInputs(const cv::Mat& photo, const cv::Mat& mask, const io::Mesh& mesh, const geom::Camera* camera) {
  RETEX_CHECK_INPUT(!photo.empty(), "image", "image is empty");
  RETEX_CHECK_INPUT(std::min(photo.cols, photo.rows) >= 16, "image", "image is {}x{}, smaller than 16 px per side", photo.cols,
                    photo.rows);
  if (!mask.empty()) {
    RETEX_CHECK_INPUT(mask.size() == photo.size(), "mask", "mask is {}x{}, the image {}x{}", mask.cols, mask.rows, photo.cols,
                      photo.rows);
    RETEX_CHECK_INPUT(cv::countNonZero(mask) > 0, "mask", "mask is empty (no object)");
  }
  RETEX_CHECK_INPUT(mesh.tri.n_faces() > 0, "shape", "the shape has no faces");
  if (camera) {
    camera->check("camera");
    RETEX_CHECK_INPUT(camera->width == photo.cols && camera->height == photo.rows, "camera",
                      "camera is {}x{}, the image {}x{}", camera->width, camera->height, photo.cols, photo.rows);
  }
}

ColorizeResult colorizeShape(cl::Context& ctx, const cv::Mat& photo_in, const cv::Mat& mask_in, const io::Mesh& mesh_in,
                             const geom::Camera* camera, const ColorizeOptions& o) {
  o.check();
  checkColorizeInputs(photo_in, mask_in, mesh_in, camera);
  Summary summary("colorize");
  Stopwatch total;
  Progress progress("colorize", 9);
  ColorizeResult res;
  auto stage = [&](const std::string& name, Stopwatch& sw) {
    summary.addTiming(name, sw.ms());
    progress.advance();
    sw.reset();
  };
  Stopwatch sw;
  nlohmann::json second_json;  // the second view estimate (summary "second_opinion")
  // 1. mask and camera.
  cv::Mat alpha;
  const cv::Mat photo = toRgbFloat(photo_in, &alpha);
  if (!mask_in.empty()) {
    res.mask = (mask_in != 0);
    if (res.mask.channels() > 1) cv::cvtColor(res.mask, res.mask, cv::COLOR_RGB2GRAY);
  } else {
    cv::Mat rgba = photo_in;
    res.mask = vision::objectMask(rgba, o.background_tolerance);
  }
  RETEX_CHECK_INPUT(cv::countNonZero(res.mask) > 0, "image", "no object found in the image");
  stage("mask", sw);
  // The mesh's segments (segment.h): its own parts, or the SDF segmentation.
  const io::Mesh& mesh = segmentMesh(ctx, mesh_in, o.segment, o.sdf, res.segments);
  stage("segmentation", sw);
  if (camera) {
    res.camera = *camera;
  } else {
    vision::ViewEstimationOptions vo = o.view;
    vo.up = o.up;
    res.view_estimate = vision::estimateView(ctx, mesh, res.mask, photo, vo);
    if (o.second_opinion && vo.descriptor != vision::ViewDescriptor::silhouette_edges) {
      // A front/back symmetric silhouette with symmetric headlight shading leaves the Lambert
      // descriptor two cameras 180° apart; the silhouette + interior-edge descriptor is the
      // other cue. When the two estimates are that far apart (> second_opinion_degrees), the
      // one whose fitted silhouette matches the photo's better (IoU) is kept.
      vision::ViewEstimationOptions v2 = vo;
      v2.descriptor = vision::ViewDescriptor::silhouette_edges;
      const vision::ViewEstimate e2 = vision::estimateView(ctx, mesh, res.mask, photo, v2);
      const double angle = vision::rotationErrorDegrees(res.view_estimate.camera, e2.camera);
      second_json = {{"angle_deg", angle}, {"iou", res.view_estimate.silhouette_iou}, {"second_iou", e2.silhouette_iou},
                     {"kept_second", false}};
      if (angle > o.second_opinion_degrees && e2.silhouette_iou > res.view_estimate.silhouette_iou) {
        res.view_estimate = e2;
        second_json["kept_second"] = true;
      }
    }
    res.camera = res.view_estimate.camera;
    res.camera_estimated = true;
  }
  stage("view_estimation", sw);
  // 2. shading removal.
  res.flattening = flattenImage(photo, res.mask, o.flatten);
  stage("flatten", sw);
  // 3. image analysis at analysis_side.
  {
    std::vector<cv::Point> pts;
    cv::findNonZero(res.mask, pts);
    const cv::Rect box = cv::boundingRect(pts);
    res.analysis_scale = std::min(1.0, double(o.analysis_side) / std::max(box.width, box.height));
    const cv::Size as(std::max(1, int(std::lround(photo.cols * res.analysis_scale))),
                      std::max(1, int(std::lround(photo.rows * res.analysis_scale))));
    cv::Mat aflat, amask;
    cv::resize(res.flattening.flat, aflat, as, 0, 0, cv::INTER_AREA);
    cv::resize(res.mask, amask, as, 0, 0, cv::INTER_NEAREST);
    amask = amask != 0;
    RETEX_CHECK_INPUT(cv::countNonZero(amask) > 0, "image", "the object vanishes at the analysis size");
    res.patches = quadTreePatches(aflat, amask, o.quadtree);
    std::vector<std::vector<float>> desc;
    for (const Patch& p : res.patches) desc.push_back(p.histogram);
    IsomapOptions io = o.isomap;
    io.seed = o.seed;
    const std::vector<double> values = isomap1d(desc, io);
    const ImageRegions small = segmentRegions(aflat, amask, res.patches, values, o.regions);
    res.regions = small;
    cv::resize(small.labels, res.regions.labels, photo.size(), 0, 0, cv::INTER_NEAREST);
    cv::resize(small.field, res.regions.field, photo.size(), 0, 0, cv::INTER_LINEAR);
    // Object pixels lost by the nearest resize take the nearest label; background stays -1.
    cv::Mat known = res.regions.labels >= 0;
    cv::Mat lf;
    res.regions.labels.convertTo(lf, CV_32F);
    cv::Mat lf3;
    cv::merge(std::vector<cv::Mat>{lf, lf, lf}, lf3);
    cv::Mat kk = known.clone();
    dilateFill(lf3, kk, 8);
    for (int y = 0; y < photo.rows; ++y)
      for (int x = 0; x < photo.cols; ++x) {
        int& l = res.regions.labels.at<int>(y, x);
        if (!res.mask.at<uchar>(y, x)) l = -1;
        else if (l < 0) l = kk.at<uchar>(y, x) ? int(std::lround(lf3.at<cv::Vec3f>(y, x)[0])) : 0;
      }
  }
  if (o.region_shading) {
    // The flattening's smoothing sigma, carried from its working size to the photo's.
    std::vector<cv::Point> pts;
    cv::findNonZero(res.mask, pts);
    const cv::Rect box = cv::boundingRect(pts);
    const double sigma = o.flatten.shading_sigma * std::max(1.0, double(std::max(box.width, box.height)) / o.flatten.working_side);
    applyRegionShading(res.flattening, photo, res.regions.labels, res.regions.count, sigma, o.flatten.max_shading);
  }
  stage("image_analysis", sw);
  // 4. segments and correspondence.
  const int segment_count = mesh.partCount();
  const geom::RasterMaps photo_maps = geom::rasterize(ctx, mesh, res.camera);
  res.segment_map = photo_maps.part;
  res.correspondence =
      matchRegions(ctx, res.segment_map, segment_count, res.regions.labels, res.regions.count, o.correspondence);
  stage("correspondence", sw);
  // 5. views, projection, seams.
  ViewSynthesisOptions vso = o.views;
  const cv::Mat& texture_source = o.synthesize_from_reflectance ? res.flattening.reflectance : photo;
  // The photo pixels the views keep (views.h photoKnownMask): seen, label-consistent, inside.
  // Regions no segment was matched to join the segment they lie in (views.h).
  const cv::Mat view_labels = o.absorb_unclaimed
                                  ? absorbUnclaimedRegions(res.regions.labels, res.segment_map, res.correspondence.segment_region)
                                  : res.regions.labels;
  res.photo_known = photoKnownMask(view_labels, res.segment_map, res.correspondence.segment_region, vso.photo_margin);
  res.views = synthesizeViews(ctx, mesh, res.camera, o.up, texture_source, view_labels, res.regions.count,
                              res.correspondence.segment_region, vso, o.seed, res.photo_known);
  stage("view_synthesis", sw);
  std::vector<ProjectionView> pv;
  for (const SynthesizedView& v : res.views) pv.push_back({v.camera, &v.maps, v.image, v.trusted});
  // The photo itself, first where it is known: its pixels at the photo's resolution (the
  // estimated view holds the same pixels resampled to synthesis_size).
  if (o.project_photo && vso.photo_known) pv.push_back({res.camera, &photo_maps, texture_source, res.photo_known, true});
  res.projection = projectViews(mesh, pv, o.up, o.projection);
  stage("projection", sw);
  res.seams = levelSeams(ctx, res.projection.texture, res.projection.texel_view, o.seams);
  {
    cv::Mat known = res.projection.texel_view >= 0;
    dilateFill(res.projection.texture, known, o.projection.fill_iterations);
  }
  stage("seams", sw);
  progress.finish();
  summary.addTiming("total", total.ms());
  // Summary.
  nlohmann::json& j = summary.json();
  j["inputs"] = o.inputs;
  j["camera"] = geom::cameraToJson(res.camera);
  j["camera_estimated"] = res.camera_estimated;
  if (res.camera_estimated) {
    j["view_estimation"] = {{"view_index", res.view_estimate.view_index},
                            {"distance", res.view_estimate.distance},
                            {"silhouette_iou", res.view_estimate.silhouette_iou},
                            {"descriptor", o.view.descriptor == vision::ViewDescriptor::lambert         ? "lambert"
                                          : o.view.descriptor == vision::ViewDescriptor::lambert_edges ? "lambert_edges"
                                                                                                       : "silhouette_edges"}};
  }
  if (!second_json.is_null()) j["second_opinion"] = second_json;
  j["image_analysis"] = {{"patches", res.patches.size()}, {"regions", res.regions.count}, {"region_area", res.regions.area}};
  nlohmann::json segs = nlohmann::json::array();
  for (int s = 0; s < segment_count; ++s)
    segs.push_back({{"segment", s}, {"name", mesh.part_names[size_t(s)]},
                    {"region", res.correspondence.segment_region[size_t(s)]},
                    {"votes", res.correspondence.votes[size_t(s)]}});
  j["segments"] = segs;
  j["segmentation"] = segmentationName(res.segments.used);
  if (res.segments.used == Segmentation::sdf) j["sdf_segmentation"] = res.segments.summary();
  j["correspondence"] = {{"render_samples", res.correspondence.render_samples},
                         {"image_samples", res.correspondence.image_samples},
                         {"cpd_iterations", res.correspondence.cpd_iterations},
                         {"cpd_sigma2", res.correspondence.sigma2},
                         {"label_agreement", res.correspondence.label_agreement}};
  nlohmann::json vj = nlohmann::json::array();
  for (size_t v = 0; v < res.views.size(); ++v)
    vj.push_back({{"name", res.views[v].name},
                  {"guide_fidelity", res.views[v].guide_fidelity},
                  {"face_share", v < res.projection.view_face_share.size() ? res.projection.view_face_share[v] : 0.0}});
  j["views"] = vj;
  j["atlas"] = {{"width", res.projection.atlas.width}, {"height", res.projection.atlas.height},
                {"charts", res.projection.atlas.charts.size()}, {"unseen_faces", res.projection.unseen_faces}};
  j["seams"] = {{"seam_texels", res.seams.seam_texels}, {"mean_jump_before", res.seams.mean_jump_before},
                {"mean_jump_after", res.seams.mean_jump_after}};
  j["seed"] = o.seed;
  res.summary = j;
  return res;
}

Projection naiveProjection(cl::Context& ctx, const io::Mesh& mesh, const cv::Mat& photo, const geom::Camera& camera,
                           const cv::Vec3d& up, const ProjectionOptions& options) {
  const geom::RasterMaps maps = geom::rasterize(ctx, mesh, camera);
  Projection p = projectViews(mesh, {{camera, &maps, toRgbFloat(photo, nullptr), {}}}, up, options);
  cv::Mat known = p.texel_view >= 0;
  dilateFill(p.texture, known, 4096);
  return p;
}

void writeColorizeOutputs(cl::Context& ctx, ColorizeResult& r, const ColorizeOptions& o, const fs::path& out_dir,
                          const fs::path& keep_dir) {
  StagedDir staged(out_dir, "output", "summary.json");
  const fs::path& tmp = staged.create();
  nlohmann::json& j = r.summary;
  auto out = [&](const std::string& role, const std::string& rel) { j["outputs"][role] = rel; };
  geom::exportTexturedShape(tmp, r.projection.uv_mesh, r.projection.texture, o.up);
  out("textured shape (glTF binary)", "shape.glb");
  out("textured shape (OBJ)", "shape.obj");
  ensureDirectory(tmp / "views");
  for (const SynthesizedView& v : r.views) {
    io::writeImage(tmp / "views" / (v.name + ".png"), v.image);
    out("view " + v.name, "views/" + v.name + ".png");
  }
  ensureDirectory(tmp / "renders");
  const geom::DeviceMesh duv = geom::DeviceMesh::upload(ctx, r.projection.uv_mesh);
  geom::TexturedOptions to;
  to.shading = geom::TexturedShading::none;
  to.background = {0, 0, 0, 0};
  io::writeImage(tmp / "renders" / "estimated_view.png", geom::renderTextured(ctx, duv, r.camera, r.projection.texture, to));
  to.shading = geom::TexturedShading::light;
  io::writeImage(tmp / "renders" / "novel_view.png",
                 geom::renderTextured(ctx, duv, geom::novelViewCamera(r.projection.uv_mesh, r.camera.width, r.camera.height, o.up),
                                      r.projection.texture, to));
  out("render from the photo's camera", "renders/estimated_view.png");
  out("render from a novel view", "renders/novel_view.png");
  io::writeImage(tmp / "segmentation.png", labelImage(r.regions.labels));
  out("image regions", "segmentation.png");
  // parts.png: the estimated view's segments, each in the colour of its matched region.
  cv::Mat matched(r.segment_map.size(), CV_32SC1, cv::Scalar(-1));
  for (int y = 0; y < matched.rows; ++y)
    for (int x = 0; x < matched.cols; ++x) {
      const int s = r.segment_map.at<int>(y, x);
      if (s >= 0 && s < int(r.correspondence.segment_region.size()))
        matched.at<int>(y, x) = r.correspondence.segment_region[size_t(s)];
    }
  cv::Mat seg = labelImage(r.segment_map), reg = labelImage(matched), parts;
  cv::hconcat(seg, reg, parts);
  io::writeImage(tmp / "parts.png", parts);
  out("mesh segments | their matched regions", "parts.png");
  if (!keep_dir.empty()) {
    ensureDirectory(keep_dir);
    io::writeImage(keep_dir / "flattened.png", r.flattening.flat);
    io::writeImage(keep_dir / "reflectance.png", r.flattening.reflectance);
    cv::Mat sh;
    cv::min(r.flattening.shading * 0.5, 1.0, sh);
    io::writeImage(keep_dir / "shading.png", sh);
    io::writeImage(keep_dir / "region_field.png", r.regions.field);
    cv::Mat pimg = r.flattening.flat.clone();
    for (const Patch& p : r.patches) {
      const double s = 1.0 / r.analysis_scale;
      cv::rectangle(pimg, cv::Rect(int(p.rect.x * s), int(p.rect.y * s), int(p.rect.width * s), int(p.rect.height * s)),
                    cv::Scalar(1, 0, 0));
    }
    io::writeImage(keep_dir / "patches.png", pimg);
    for (const SynthesizedView& v : r.views) {
      io::writeImage(keep_dir / ("guide_" + v.name + ".png"), labelImage(v.guide));
      if (!v.known.empty()) io::writeImage(keep_dir / ("known_" + v.name + ".png"), v.known);
    }
    if (!r.photo_known.empty()) io::writeImage(keep_dir / "photo_known.png", r.photo_known);
    io::writeImage(keep_dir / "uv_layout.png", geom::uvLayoutImage(r.projection.uv_mesh, r.projection.atlas));
  }
  out("summary", "summary.json");
  writeFileAtomic(tmp / "summary.json", j.dump(1));
  staged.commit();
}

}  // namespace retex::colorize
