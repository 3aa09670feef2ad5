#include "pipelines/transfer/pipeline.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <unistd.h>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/memory.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/summary.h"
#include "geom/raster.h"
#include "geom/textured.h"
#include "geom/textured_shape.h"
#include "geom/uv_charts.h"
#include "io/exr.h"
#include "io/export.h"
#include "io/image.h"
#include "pipelines/transfer/output.h"
#include "pipelines/transfer/trust.h"
#include "vision/object_mask.h"

namespace retex::transfer {

namespace {

// Host bytes of `groups` base textures of side n, a coarse bound: the float RGB texture
// plus quilting's working images and the 8-bit export, taken as 4x the texture.
std::uint64_t baseTextureBytes(int n, std::size_t groups) {
  return std::uint64_t(groups) * std::uint64_t(n) * std::uint64_t(n) * 12 * 4;
}

}  // namespace

namespace {

using nlohmann::json;

void writeJson(const fs::path& path, const json& j) { writeFileAtomic(path, j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n"); }

}  // namespace

std::vector<char> inwardWoundParts(const io::Mesh& mesh, const geom::RasterMaps& maps, const geom::Camera& cam) {
  std::vector<double> inward(size_t(mesh.partCount()), 0.0), outward(size_t(mesh.partCount()), 0.0);
  const cv::Vec3d c = cam.center();
  for (int y = 0; y < maps.face.rows; ++y)
    for (int x = 0; x < maps.face.cols; ++x) {
      const int part = maps.part.at<int>(y, x);
      if (maps.face.at<int>(y, x) < 0 || part < 0 || part >= mesh.partCount()) continue;
      const cv::Vec3d X = cam.unproject(x + 0.5, y + 0.5, maps.depth.at<float>(y, x));
      const cv::Vec3f n = maps.face_normal.at<cv::Vec3f>(y, x);
      const double d = n[0] * (X[0] - c[0]) + n[1] * (X[1] - c[1]) + n[2] * (X[2] - c[2]);
      (d > 0 ? inward : outward)[size_t(part)] += 1;
    }
  std::vector<char> out(size_t(mesh.partCount()), 0);
  for (size_t p = 0; p < out.size(); ++p) out[p] = inward[p] > outward[p] ? 1 : 0;
  return out;
}

namespace {

// groups.json's record of the reference's extension through the mesh (exemplar.h).
json exemplarJson(const BaseTexture& t) {
  const ExtendedExemplar& e = t.extension;
  json j = {{"source", e.used ? "mesh" : "reference_patch"},
            {"shading_divided", t.shading_divided},
            {"slow_variation_divided", t.nonstationarity_corrected},
            {"slow_variation_photo", t.nonstationarity_photo},
            {"width", t.exemplar.cols},
            {"height", t.exemplar.rows}};
  if (t.stationarity_checked)
    j["stationarity"] = {{"action", t.stationarity.action},
                         {"texels", t.stationarity.texels},
                         {"near_discontinuity", t.stationarity.near_discontinuity},
                         {"inhomogeneous", t.stationarity.inhomogeneous},
                         {"before", {t.exemplar_before_check.width, t.exemplar_before_check.height}},
                         {"crop", {t.stationarity.crop.x, t.stationarity.crop.y, t.stationarity.crop.width,
                                   t.stationarity.crop.height}}};
  if (e.region_faces > 0 || !e.reason.empty()) {
    j["extension"] = {{"used", e.used},
                      {"reason", e.reason},
                      {"region_faces", e.region_faces},
                      {"chart_faces", e.chart_faces},
                      {"chart_angle_distortion", e.chart_angle_distortion},
                      {"chart_area_distortion", e.chart_area_distortion},
                      {"kept_texels", e.kept_texels},
                      {"trusted_cells", t.extension_trust.trusted_cells},
                      {"cells", t.extension_trust.cells}};
  }
  return j;
}

// The texel density of the photo when no patch gives one: f / median depth of S.
double cameraDensity(const geom::Camera& cam, const geom::RasterMaps& maps) {
  std::vector<float> d;
  for (int y = 0; y < maps.depth.rows; ++y)
    for (int x = 0; x < maps.depth.cols; ++x)
      if (maps.face.at<int>(y, x) >= 0) d.push_back(maps.depth.at<float>(y, x));
  if (d.empty()) return 100;
  std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
  if (cam.orthographic) return cam.K(0, 0);
  return cam.K(0, 0) / std::max(1e-6, double(d[d.size() / 2]));
}

// Uniform mix of the basis when no pixel pair constrains the lights.
IlluminationEstimate uniformIllumination(const cv::Mat& photo, const geom::ShadingBasis& basis) {
  IlluminationEstimate e;
  const size_t K = basis.images.size();
  for (auto& c : e.coefficients) c.assign(K, 1.0 / double(K));
  cv::Mat s(photo.size(), CV_32FC1, cv::Scalar(0));
  for (const cv::Mat& b : basis.images) s += b / double(K);
  e.shading = cv::Mat(photo.size(), CV_32FC3, cv::Scalar::all(std::numeric_limits<double>::quiet_NaN()));
  e.reflectance = cv::Mat(photo.size(), CV_32FC3, cv::Scalar::all(0));
  const cv::Mat lin = srgbToLinear(photo);
  for (int y = 0; y < s.rows; ++y)
    for (int x = 0; x < s.cols; ++x) {
      if (!basis.coverage.at<uchar>(y, x)) continue;
      const float v = s.at<float>(y, x);
      e.shading.at<cv::Vec3f>(y, x) = cv::Vec3f::all(v);
      e.reflectance.at<cv::Vec3f>(y, x) = lin.at<cv::Vec3f>(y, x) / std::max(v, 0.01f);
    }
  return e;
}

cv::Mat previewOf(const cv::Mat& single, double scale) {
  cv::Mat p;
  single.convertTo(p, CV_32F, scale);
  cv::Mat m;
  cv::cvtColor(cv::min(cv::max(p, 0.0), 1.0), m, cv::COLOR_GRAY2RGB);
  return m;
}

}  // namespace

void TransferOptions::check() const {
  RETEX_CHECK_ARG(texture_size >= 16 && texture_size <= 16384, "texture_size", "must be 16..16384, got {}",
                  texture_size);
  RETEX_CHECK_ARG(std::isfinite(cv::norm(up)) && cv::norm(up) > 1e-12, "up", "up must be finite and non-zero");
  RETEX_CHECK_ARG(min_camera_overlap >= 0 && min_camera_overlap <= 1, "min_camera_overlap", "must be in [0, 1]");
  RETEX_CHECK_ARG(background_tolerance > 0 && background_tolerance < 1, "background_tolerance", "must be in (0, 1)");
  view.check();
  patches.check();
  registration.check();
  grouping.check();
  shading.check();
  RETEX_CHECK_ARG(std::isfinite(light_distance_radii) && (light_distance_radii == 0 || light_distance_radii > 1),
                  "light_distance_radii", "must be 0 (directional) or above 1 (outside the bounding sphere), got {}",
                  light_distance_radii);
  RETEX_CHECK_ARG(basis_normals == "auto" || basis_normals == "flat" || basis_normals == "crease" ||
                      basis_normals == "vertex",
                  "basis_normals", "must be auto, flat, crease or vertex, got '{}'", basis_normals);
  RETEX_CHECK_ARG(crease_angle_deg == -1 || (crease_angle_deg >= 0 && crease_angle_deg <= 180), "crease_angle_deg",
                  "must be in [0, 180] (or -1: vertex normals), got {}", crease_angle_deg);
  illumination.check();
  orientation.check();
  BaseTextureOptions b = base;
  b.size = texture_size;
  b.check();
}

TransferResult runTransfer(cl::Context& ctx, const cv::Mat& photo_in, const io::Mesh& mesh_in,
                           const geom::Camera* camera, const TransferOptions& options, const fs::path& out_dir_in) {
  options.check();
  Summary summary("transfer");
  Stopwatch total, sw;
  TransferResult result;
  // Progress on stderr (a terminal only, not with --quiet): one step per stage.
  Progress progress("transfer", 11);
  auto stageDone = [&](const std::string& stage, double ms) {
    summary.addTiming(stage, ms);
    progress.advance();
  };

  // ---- inputs (everything checked before anything is written) ----
  RETEX_CHECK_INPUT(!photo_in.empty(), "image", "photo is empty");
  const int min_side = int(std::ceil(std::sqrt(double(options.patches.min_area) + 1)));
  RETEX_CHECK_INPUT(std::min(photo_in.cols, photo_in.rows) >= min_side, "image",
                    "photo is {}x{}, smaller than one patch ({} px per side for more than {} px)", photo_in.cols,
                    photo_in.rows, min_side, options.patches.min_area);
  const cv::Mat mask = vision::objectMask(photo_in, options.background_tolerance);
  cv::Mat photo;
  {
    std::vector<cv::Mat> ch;
    cv::split(photo_in, ch);
    ch.resize(3);
    cv::merge(ch, photo);
    photo.convertTo(photo, CV_32FC3);
  }
  io::Mesh mesh = mesh_in;
  RETEX_CHECK_INPUT(mesh.faceCount() > 0, "shape", "the shape has no faces");
  if (mesh.partCount() == 1)
    log().warn("the shape has no part segmentation: it is treated as one part ('{}'), one material", mesh.part_names[0]);
  StagedDir staged(out_dir_in, "output", "summary.json", options.clean_output);
  // Memory before any is spent: at least one base texture of texture_size^2 (checked again
  // per group at stage 6) and the shading basis at the photo's size (checked by the basis).
  checkHostMemory(baseTextureBytes(options.texture_size, 1), fmt::format("a {}^2 base texture", options.texture_size),
                  "texture_size");
  stageDone("inputs", sw.ms());

  // ---- 1. camera ----
  sw.reset();
  geom::Camera cam;
  json view_json;
  if (camera) {
    cam = *camera;
    cam.check("camera");
    RETEX_CHECK_INPUT(cam.width == photo.cols && cam.height == photo.rows, "camera",
                      "camera is {}x{} but the photo is {}x{}", cam.width, cam.height, photo.cols, photo.rows);
  } else {
    vision::ViewEstimationOptions vo = options.view;
    vo.up = options.up;
    const vision::ViewEstimate ve = vision::estimateView(ctx, mesh, mask, photo, vo);
    cam = ve.camera;
    result.camera_estimated = true;
    view_json = {{"view_index", ve.view_index},
                 {"distance", ve.distance},
                 {"silhouette_iou", ve.silhouette_iou},
                 {"rotation_from_view_degrees", ve.rotation_from_view_degrees}};
  }
  stageDone("camera", sw.ms());
  result.camera = cam;

  // ---- rasterize S under the camera ----
  sw.reset();
  // The raster maps' normals drive patch growth (η). S's vertex normals (OBJ without vn:
  // averaged over every face around a vertex) bend every face of a low-poly table, and no
  // planar patch grows on it; crease-angle corner normals keep those faces flat. They are
  // used when the vertex normals grow no patch at all (measured: crease normals grow
  // 1.3-10x the patch area on every scene, but on the shared red_chair / pello_permissive
  // they lost the base-texture figures that the vertex normals win by 1-3%, docs/transfer.md).
  // (So the patches keep the vertex normals first even though S's own corner normals are
  // now split at a crease by default, io/mesh.h.)
  geom::RasterMaps maps = geom::rasterize(geom::DeviceMesh::upload(ctx, mesh, geom::kVertexNormals), cam).download();
  stageDone("rasterize", sw.ms());
  const cv::Mat covered = maps.face >= 0;
  const double mask_px = cv::countNonZero(mask);
  const double overlap = cv::countNonZero(covered & mask) / mask_px;
  RETEX_CHECK_INPUT(overlap >= options.min_camera_overlap, "camera",
                    "the shape covers only {:.1f}% of the photo's object under this camera (at least {:.0f}% needed): "
                    "the camera misses the object",
                    100 * overlap, 100 * options.min_camera_overlap);

  // ---- the output folder (temporary sibling) ----
  const fs::path tmp_dir = staged.create();
  ensureDirectory(tmp_dir / "textures");
  ensureDirectory(tmp_dir / "renders");
  const fs::path keep = options.keep_intermediates;
  if (!keep.empty()) ensureDirectory(keep);
  if (!keep.empty()) {
    io::writeImage(keep / "mask.png", mask);
    io::writeImage(keep / "coverage.png", covered);
  }

  // ---- 2. patches ----
  sw.reset();
  auto patchArea = [](const PatchSet& p) {
    double a = 0;
    for (const Patch& q : p.patches) a += q.square.area();
    return a;
  };
  PatchSet ps = extractPatches(photo, mask, maps, cam, options.patches);
  std::string patch_normals = "vertex";
  const double patch_area_vertex = patchArea(ps);
  double patch_area_crease = -1;  // -1: not tried
  // A mesh with its own normals (OBJ vn, e.g. a box's face normals) keeps them here: the vertex
  // normals average them and bend every face as well (kitchen_walnut: 0 patches, both parts plain).
  if (ps.patches.empty() && options.crease_angle_deg >= 0) {
    geom::RasterMaps crease_maps =
        geom::rasterize(geom::DeviceMesh::upload(ctx, mesh, options.crease_angle_deg), cam).download();
    PatchSet pc = extractPatches(photo, mask, crease_maps, cam, options.patches);
    patch_area_crease = patchArea(pc);
    if (!pc.patches.empty()) {
      maps = std::move(crease_maps);
      ps = std::move(pc);
      patch_normals = mesh.has_normals ? "file" : "crease";
    }
  }
  stageDone("patches", sw.ms());
  result.patches = int(ps.patches.size());
  if (ps.patches.empty()) log().warn("no planar patch was found on the photo: every material group gets a plain colour");

  // ---- 3. registration ----
  sw.reset();
  std::vector<PreparedPatch> prepared;
  for (const Patch& p : ps.patches) prepared.push_back(preparePatch(p.image, p.mask, options.registration));
  const RegistrationGraph graph = registerPatches(prepared, options.registration);
  stageDone("registration", sw.ms());
  result.registrations = graph.tried_pairs;
  result.successes = graph.successes;

  // ---- 4. grouping ----
  sw.reset();
  const Grouping grouping = groupMaterials(mesh, ps.patches, graph, photo, mask, maps.part, options.grouping);
  stageDone("grouping", sw.ms());
  result.groups = int(grouping.groups.size());

  // ---- 5. illumination ----
  IlluminationOptions io_opts = options.illumination;
  io_opts.seed = options.seed;
  // S's render moved onto the photo's outline: one affine map from S's coverage, which every
  // basis shares (the basis rasterizes the same mesh with the same camera), applied to the
  // basis images below and to the part map here.
  const SilhouetteAlignment alignment = alignSilhouette(maps.face >= 0, mask, io_opts);
  cv::Mat part_map = maps.part.clone();
  part_map.setTo(-1, maps.face < 0);
  if (alignment.applied) {
    cv::Mat part_f;
    part_map.convertTo(part_f, CV_32F);
    alignImage(part_f, alignment, true, -1).convertTo(part_map, CV_32S);
  }
  // Material regions for the stationarity sets: the photo's object pixels labelled by the
  // group of S's part under them.
  cv::Mat regions(photo.size(), CV_32SC1, cv::Scalar(-1));
  for (int y = 0; y < regions.rows; ++y)
    for (int x = 0; x < regions.cols; ++x) {
      const int part = part_map.at<int>(y, x);
      if (!mask.at<uchar>(y, x) || part < 0 || part >= mesh.partCount()) continue;
      regions.at<int>(y, x) = grouping.group_of_part[size_t(part)];
    }
  geom::ShadingOptions so = options.shading;
  if (so.light_distance == 0 && options.light_distance_radii > 0) {
    const auto [lo, hi] = mesh.bounds();
    so.light_distance = float(options.light_distance_radii * 0.5 * (hi - lo).norm());
  }
  std::vector<std::pair<std::string, double>> normal_modes;  // (name, crease angle for flattenCorners)
  if (options.basis_normals == "auto" || options.basis_normals == "flat") normal_modes.push_back({"flat", 0.0});
  if (options.basis_normals == "auto" || options.basis_normals == "crease")
    normal_modes.push_back({"crease", options.crease_angle_deg < 0 ? geom::kVertexNormals : options.crease_angle_deg});
  if (options.basis_normals == "vertex") normal_modes.push_back({"vertex", geom::kVertexNormals});
  const std::vector<PixelPair> pairs = pairsFromRegistrations(ps.patches, graph);
  geom::ShadingBasis basis;
  IlluminationEstimate illum;
  bool illum_fallback = false;
  std::string basis_normals_used;
  json normal_energies = json::object();
  json basis_energies = json::object();  // per basis variant ("flat", "flat+falloff", ...)
  bool basis_falloff = false;            // the kept basis has the 1/r² falloff
  double shading_basis_ms = 0, illumination_ms = 0;
  std::vector<std::pair<std::string, std::vector<float>>> tried;  // (mode, corner normals) rendered so far
  for (const auto& [mode, crease] : normal_modes) {
    sw.reset();
    geom::MeshCorners corners = geom::flattenCorners(mesh, crease);
    // Modes with the same corner normals (file normals; a mesh whose creases are all sharper
    // than the crease angle) give the same basis and estimate: rendered once.
    auto same = std::find_if(tried.begin(), tried.end(), [&](const auto& t) { return t.second == corners.normals; });
    if (same != tried.end()) {
      if (normal_energies.contains(same->first)) normal_energies[mode] = normal_energies[same->first];
      continue;
    }
    tried.push_back({mode, corners.normals});
    const geom::DeviceMesh bmesh = geom::DeviceMesh::upload(ctx, corners);
    const geom::ShadingBasis rendered = geom::renderShadingBasis(ctx, bmesh, cam, so);
    shading_basis_ms += sw.ms();
    // Point lights fall off as 1/r² (the photo's lights are real point lights), but the basis
    // lights sit at a guessed distance (light_distance_radii), so the falloff's strength is
    // a guess too: "auto" fits both bases and keeps the lower energy (docs/transfer.md §5,
    // measured). Applied in S's own render frame, before the alignment moves the images.
    std::vector<bool> falloffs;
    if (so.light_distance > 0 && io_opts.light_falloff != "off") falloffs.push_back(true);
    if (so.light_distance == 0 || io_opts.light_falloff != "on") falloffs.push_back(false);
    for (const bool falloff : falloffs) {
      sw.reset();
      geom::ShadingBasis b = rendered;
      for (cv::Mat& img : b.images) img = img.clone();
      if (falloff) applyInverseSquareFalloff(b.images, b.directions, maps.depth, b.coverage, cam, so.light_distance);
      if (alignment.applied) {
        for (cv::Mat& img : b.images) img = alignImage(img, alignment, false, 0);
        b.coverage = alignImage(b.coverage, alignment, true, 0);
        if (!b.ambient_occlusion.empty()) b.ambient_occlusion = alignImage(b.ambient_occlusion, alignment, false, 1);
      }
      shading_basis_ms += sw.ms();
      sw.reset();
      const std::string variant = mode + (falloff ? "+falloff" : "");
      try {
        IlluminationEstimate e = estimateIllumination(photo, b.images, b.coverage, pairs, io_opts, regions);
        basis_energies[variant] = e.energy;
        if (!normal_energies.contains(mode) || e.energy < normal_energies[mode].get<double>())
          normal_energies[mode] = e.energy;
        if (basis_normals_used.empty() || illum_fallback || e.energy < illum.energy) {
          illum = std::move(e);
          basis = std::move(b);
          basis_normals_used = mode;
          basis_falloff = falloff;
          illum_fallback = false;
        }
      } catch (const InvalidInput& e) {
        if (!basis_normals_used.empty()) continue;
        log().warn("illumination: {} -- using the uniform mix of the basis lights", e.message());
        illum = uniformIllumination(photo, b);
        basis = std::move(b);
        basis_normals_used = mode;
        basis_falloff = falloff;
        illum_fallback = true;
      }
      illumination_ms += sw.ms();
    }
  }
  stageDone("shading_basis", shading_basis_ms);
  stageDone("illumination", illumination_ms);

  // ---- 6. trustable regions, hole filling, base textures ----
  sw.reset();
  BaseTextureOptions bo = options.base;
  bo.size = options.texture_size;
  cv::Mat discontinuities;  // S's discontinuities for every group's stationarity check
  if (bo.stationarity.enabled) discontinuities = discontinuityMap(maps, mask, bo.stationarity);
  SurfaceView surface{&mesh, &maps, &cam, &photo, &mask, ps.texels_per_unit};
  if (!discontinuities.empty()) surface.discontinuities = &discontinuities;
  checkHostMemory(baseTextureBytes(bo.size, grouping.groups.size()),
                  fmt::format("{} base textures of {}^2", grouping.groups.size(), bo.size), "texture_size");
  std::vector<BaseTexture> textures;
  for (size_t k = 0; k < grouping.groups.size(); ++k)
    textures.push_back(buildBaseTexture(ctx, grouping.groups[k], ps.patches, prepared, illum.shading, bo,
                                        options.seed + 101 * k, surface));
  stageDone("base_textures", sw.ms());

  // ---- 7. UVs and the atlas ----
  sw.reset();
  double tpu = ps.texels_per_unit > 0 ? ps.texels_per_unit : cameraDensity(cam, maps);
  geom::UvChartOptions uo;
  uo.texels_per_unit = tpu;
  uo.up = options.up;
  uo.seed = options.seed;
  std::vector<GroupOrientation> orient;
  for (size_t k = 0; k < grouping.groups.size(); ++k)
    orient.push_back(groupOrientation(grouping.groups[k], ps.patches, textures[k], uo, options.orientation));
  uo.part_rotation_deg.assign(size_t(mesh.partCount()), 0.0);
  uo.part_forward_rotation_deg.assign(size_t(mesh.partCount()), 0.0);
  for (int p = 0; p < mesh.partCount(); ++p) {
    const GroupOrientation& go = orient[size_t(grouping.group_of_part[size_t(p)])];
    uo.part_rotation_deg[size_t(p)] = go.up.rotation_deg;
    uo.part_forward_rotation_deg[size_t(p)] = go.forward.rotation_deg;
  }
  // Right direction (Wang §4.4's right-direction flip): the rectified patches, hence the
  // base textures, are views from outside; a part whose visible faces are wound inward
  // (winding normal away from the camera) would show its texture mirrored, so its charts
  // are mirrored (docs/transfer.md, "Orientation").
  if (options.right_direction) uo.part_mirror = inwardWoundParts(mesh, maps, cam);
  uo.part_mirror.resize(size_t(mesh.partCount()), 0);
  io::Mesh uv_mesh = mesh;
  const geom::UvAtlas atlas = chartsThatFit(uv_mesh, uo);
  result.texels_per_unit = atlas.texels_per_unit;
  std::vector<cv::Mat> group_images;
  for (const BaseTexture& t : textures) group_images.push_back(t.texture);
  const cv::Mat atlas_image = buildAtlas(atlas, grouping.group_of_part, group_images, uo.margin);
  stageDone("uv_atlas", sw.ms());

  // ---- 8. outputs ----
  sw.reset();
  geom::exportTexturedShape(tmp_dir, uv_mesh, atlas_image, options.up);
  json groups = json::array();
  for (size_t k = 0; k < grouping.groups.size(); ++k) {
    const MaterialGroup& g = grouping.groups[k];
    const std::string name = fmt::format("group_{}.png", k);
    io::writeImage(tmp_dir / "textures" / name, textures[k].texture);
    json parts = json::array(), mirrored = json::array();
    for (int p : g.parts) {
      parts.push_back(mesh.part_names[size_t(p)]);
      if (uo.part_mirror[size_t(p)]) mirrored.push_back(mesh.part_names[size_t(p)]);
    }
    json plain = nullptr;
    if (textures[k].plain) plain = json::array({g.plain_color[0], g.plain_color[1], g.plain_color[2]});
    groups.push_back({{"id", int(k)},
                      {"texture", name},
                      {"parts", parts},
                      {"up", vec3Json(options.up / cv::norm(options.up))},
                      {"texture_rotation_degrees", orient[k].up.rotation_deg},
                      {"texture_rotation_forward_degrees", orient[k].forward.rotation_deg},
                      {"up_source", orient[k].up.source},
                      {"forward_source", orient[k].forward.source},
                      {"mirrored_parts", mirrored},
                      {"orientation_voters", orient[k].voters},
                      {"patch_rotations_degrees", {{"up", orient[k].up.patch_rotation_deg},
                                                   {"forward", orient[k].forward.patch_rotation_deg}}},
                      {"texels_per_unit", atlas.texels_per_unit},
                      {"plain_color", plain},
                      {"patches", g.patches.size()},
                      {"reference_patch", textures[k].reference_patch},
                      {"trusted_cells", textures[k].trust.trusted_cells},
                      {"cells", textures[k].trust.cells},
                      {"hole_fraction", textures[k].hole_fraction},
                      {"tiling_share", textures[k].tiling_share},
                      {"exemplar", exemplarJson(textures[k])}});
  }
  writeJson(tmp_dir / "textures" / "groups.json", json{{"groups", groups}});
  json lights = lightsToJson(illum, basis.directions);
  lights["coefficients"] = {{"R", illum.coefficients[0]}, {"G", illum.coefficients[1]}, {"B", illum.coefficients[2]}};
  lights["energy"] = illum.energy;
  lights["energy_uniform"] = illum.energy_uniform;
  lights["pairs_used"] = illum.pairs_used;
  lights["fallback_uniform"] = illum_fallback;
  lights["stationarity_pairs"] = illum.stationarity_pairs;
  lights["basis_normals"] = basis_normals_used;
  lights["basis_normal_energies"] = normal_energies;
  lights["light_distance"] = so.light_distance;
  lights["light_falloff"] = basis_falloff;
  lights["basis_energies"] = basis_energies;
  lights["silhouette_alignment"] = {
      {"applied", alignment.applied},
      {"warp", {{alignment.warp(0, 0), alignment.warp(0, 1), alignment.warp(0, 2)},
                {alignment.warp(1, 0), alignment.warp(1, 1), alignment.warp(1, 2)}}},
      {"iou_before", alignment.iou_before},
      {"iou_after", alignment.iou_after}};
  {
    // What `retex insert` needs to render the same basis (insert.h).
    BasisSettings bs;
    bs.shading = so;
    bs.normals = basis_normals_used;
    bs.light_falloff = basis_falloff;
    const auto used = std::find_if(normal_modes.begin(), normal_modes.end(),
                                   [&](const auto& m) { return m.first == basis_normals_used; });
    bs.crease_angle_deg = used != normal_modes.end() ? used->second : 0.0;
    bs.up = options.up / cv::norm(options.up);
    bs.rig = geom::detail::lightRig(geom::flattenCorners(mesh, bs.crease_angle_deg).positions);
    lights["basis"] = basisSettingsJson(bs);
  }
  writeJson(tmp_dir / "illumination.json", lights);
  io::writeExr(tmp_dir / "shading.exr", illum.shading, {"R", "G", "B"});
  geom::writeCamera(tmp_dir / "camera.json", cam);
  {
    const geom::DeviceMesh duv = geom::DeviceMesh::upload(ctx, uv_mesh);
    geom::TexturedOptions to;
    to.shading = geom::TexturedShading::image;
    to.shading_image = renderFactor(illum.shading);
    io::writeImage(tmp_dir / "renders" / "estimated_view.png", geom::renderTextured(ctx, duv, cam, atlas_image, to));
    geom::TexturedOptions tn;
    tn.shading = geom::TexturedShading::light;
    io::writeImage(tmp_dir / "renders" / "novel_view.png",
                   geom::renderTextured(ctx, duv, geom::novelViewCamera(uv_mesh, cam.width, cam.height, options.up),
                                        atlas_image, tn));
  }
  stageDone("write", sw.ms());

  // ---- intermediates ----
  if (!keep.empty()) {
    ensureDirectory(keep / "patches");
    json pj = json::array();
    for (size_t i = 0; i < ps.patches.size(); ++i) {
      const Patch& p = ps.patches[i];
      io::writeImage(keep / "patches" / fmt::format("patch_{:03d}.png", i), p.image);
      io::writeImage(keep / "patches" / fmt::format("patch_{:03d}_mask.png", i), p.mask);
      pj.push_back({{"index", i},
                    {"square", {p.square.x, p.square.y, p.square.width, p.square.height}},
                    {"part", p.part},
                    {"normal", vec3Json(p.normal)},
                    {"area_world", p.area_world}});
    }
    writeJson(keep / "patches.json",
              {{"patches", pj}, {"seeds", ps.seeds}, {"grown", ps.grown}, {"texels_per_unit", ps.texels_per_unit}});
    json rj = json::array();
    for (const Registration& r : graph.pairs)
      rj.push_back({{"a", r.a},
                    {"b", r.b},
                    {"angle_degrees", r.angle_degrees},
                    {"energy", std::isfinite(r.energy) ? json(r.energy) : json(nullptr)},
                    {"overlap", r.overlap},
                    {"agreeing", r.agreeing},
                    {"success", r.success}});
    writeJson(keep / "registrations.json", {{"pairs", rj},
                                           {"candidate_pairs", graph.candidate_pairs},
                                           {"tried_pairs", graph.tried_pairs},
                                           {"successes", graph.successes}});
    json gj = json::array();
    for (const MaterialGroup& g : grouping.groups)
      gj.push_back({{"parts", g.parts}, {"patches", g.patches}, {"plain", g.plain}});
    json reasons = json::object();
    for (int p = 0; p < mesh.partCount(); ++p) reasons[mesh.part_names[size_t(p)]] = grouping.reason[size_t(p)];
    writeJson(keep / "grouping.json", {{"groups", gj}, {"reason", reasons}});
    ensureDirectory(keep / "shading_basis");
    io::writeImage(keep / "shading_basis" / "sky.png", previewOf(geom::toGamma(geom::skyShading(basis)), 1.0));
    for (size_t k = 0; k < basis.images.size(); k += std::max<size_t>(1, basis.images.size() / 8))
      io::writeImage(keep / "shading_basis" / fmt::format("light_{:03d}.png", k), previewOf(basis.images[k], 1.0));
    io::writeImage(keep / "estimated_shading.png", geom::toGamma(cv::max(illum.shading, 0.0)));
    ensureDirectory(keep / "base");
    for (size_t k = 0; k < textures.size(); ++k) {
      if (textures[k].plain) continue;
      io::writeImage(keep / "base" / fmt::format("group_{}_reflectance.png", k), textures[k].reflectance);
      io::writeImage(keep / "base" / fmt::format("group_{}_hole.png", k), textures[k].hole);
      io::writeImage(keep / "base" / fmt::format("group_{}_exemplar.png", k), textures[k].exemplar);
      if (!textures[k].exemplar_source.empty()) {
        std::vector<cv::Mat> sc;
        cv::split(textures[k].exemplar_source, sc);
        cv::Mat known;
        textures[k].exemplar_known.convertTo(known, CV_32F, 1.0 / 255.0);
        cv::Mat packed;
        cv::merge(std::vector<cv::Mat>{sc[0], sc[1], known}, packed);
        io::writeExr(keep / "base" / fmt::format("group_{}_exemplar_source.exr", k), packed, {"X", "Y", "known"});
      }
    }
    io::writeImage(keep / "uv_layout.png", geom::uvLayoutImage(uv_mesh, atlas));
  }

  // ---- summary, then the rename ----
  json& j = summary.json();
  j["inputs"] = options.inputs;
  j["options"] = {{"texture_size", options.texture_size},
                  {"up", vec3Json(options.up)},
                  {"seed", options.seed},
                  {"lights", options.shading.lights},
                  {"patch_grid", options.patches.grid},
                  {"keep_intermediates", options.keep_intermediates}};
  j["device"] = deviceSummary(ctx);
  j["camera"] = geom::cameraToJson(cam);
  j["camera_estimated"] = result.camera_estimated;
  if (!view_json.is_null()) j["view_estimation"] = view_json;
  j["figures"] = {{"photo_width", photo.cols},
                  {"photo_height", photo.rows},
                  {"object_pixels", mask_px},
                  {"camera_overlap", overlap},
                  {"seeds", ps.seeds},
                  {"patches", result.patches},
                  {"candidate_pairs", graph.candidate_pairs},
                  {"tried_pairs", graph.tried_pairs},
                  {"successful_registrations", graph.successes},
                  {"groups", result.groups},
                  {"pixel_pairs", pairs.size()},
                  {"patch_normals", patch_normals},
                  {"patch_area_vertex_normals", patch_area_vertex},
                  {"patch_area_crease_normals", patch_area_crease},
                  {"illumination_energy", illum.energy},
                  {"illumination_energy_uniform", illum.energy_uniform},
                  {"texels_per_unit", atlas.texels_per_unit},
                  {"atlas_width", atlas.width},
                  {"atlas_height", atlas.height},
                  {"uv_charts", atlas.charts.size()}};
  progress.finish();
  summary.addTiming("total", total.ms());
  summary.write(tmp_dir / "summary.json");
  result.summary = j;

  staged.commit();
  return result;
}

}  // namespace retex::transfer
