#include "pipelines/transfer/propagate.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>

#include <fmt/format.h>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/summary.h"
#include "geom/raster.h"
#include "geom/textured.h"
#include "geom/textured_shape.h"
#include "geom/uv_charts.h"
#include "geom/views.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/output.h"

namespace retex::transfer {

namespace {

using nlohmann::json;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// A part's axis-aligned box in the mesh's normalized frame (box centred, unit diagonal).
struct PartBox {
  cv::Vec3d center{0, 0, 0}, extent{0, 0, 0};
  double area = 0;
  bool empty = true;
};

std::vector<PartBox> partBoxes(const io::Mesh& mesh) {
  const auto [lo, hi] = mesh.bounds();
  const cv::Vec3d c((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  const double diag = std::max(1e-12, double((hi - lo).norm()));
  std::vector<cv::Vec3d> plo(size_t(mesh.partCount()), cv::Vec3d::all(std::numeric_limits<double>::infinity()));
  std::vector<cv::Vec3d> phi(size_t(mesh.partCount()), cv::Vec3d::all(-std::numeric_limits<double>::infinity()));
  std::vector<PartBox> boxes(size_t(mesh.partCount()));
  for (const auto f : mesh.tri.faces()) {
    const int p = mesh.partOf(f);
    PartBox& b = boxes[size_t(p)];
    b.empty = false;
    std::vector<cv::Vec3d> v;
    for (const auto vh : f.vertices()) {
      const auto q = mesh.tri.point(vh);
      const cv::Vec3d x((q[0] - c[0]) / diag, (q[1] - c[1]) / diag, (q[2] - c[2]) / diag);
      v.push_back(x);
      for (int k = 0; k < 3; ++k) {
        plo[size_t(p)][k] = std::min(plo[size_t(p)][k], x[k]);
        phi[size_t(p)][k] = std::max(phi[size_t(p)][k], x[k]);
      }
    }
    if (v.size() == 3) b.area += 0.5 * cv::norm((v[1] - v[0]).cross(v[2] - v[0]));
  }
  for (size_t p = 0; p < boxes.size(); ++p)
    if (!boxes[p].empty) {
      boxes[p].center = (plo[p] + phi[p]) * 0.5;
      boxes[p].extent = phi[p] - plo[p];
    }
  return boxes;
}

json readJsonFile(const fs::path& path, const std::string& subject) {
  std::ifstream in(path);
  RETEX_CHECK_INPUT(in.good(), subject, "cannot read '{}'", path.string());
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw InvalidInput(fmt::format("'{}' is not valid JSON: {}", path.string(), e.what()), subject);
  }
}

}  // namespace

TransferOutput loadTransferOutput(const fs::path& dir) {
  const std::string subject = "from";
  RETEX_CHECK_INPUT(fs::is_directory(dir), subject, "'{}' is not a folder", dir.string());
  for (const char* f : {"shape.obj", "camera.json", "textures/groups.json"})
    RETEX_CHECK_INPUT(fs::exists(dir / f), subject, "'{}' is not a transfer output: {} is missing", dir.string(), f);
  TransferOutput out;
  out.dir = dir;
  try {
    out.shape = io::readMesh(dir / "shape.obj");
    out.camera = geom::readCamera(dir / "camera.json");
  } catch (const InvalidInput& e) {
    throw InvalidInput(e.message(), subject);
  }
  const json j = readJsonFile(dir / "textures" / "groups.json", subject);
  out.group_of_part.assign(size_t(out.shape.partCount()), -1);
  try {
    const json& groups = j.at("groups");
    RETEX_CHECK_INPUT(groups.is_array() && !groups.empty(), subject, "groups.json lists no material group");
    for (const json& g : groups) {
      GroupTexture t;
      t.id = g.at("id").get<int>();
      t.file = g.at("texture").get<std::string>();
      RETEX_CHECK_INPUT(t.file.find('/') == std::string::npos && t.file.find("..") == std::string::npos, subject,
                        "groups.json: texture '{}' is not a file name", t.file);
      t.texture = io::readImage(dir / "textures" / t.file, {3, false});
      for (const json& p : g.at("parts")) t.parts.push_back(p.get<std::string>());
      const auto up = g.at("up").get<std::vector<double>>();
      RETEX_CHECK_INPUT(up.size() == 3, subject, "groups.json: 'up' of group {} is not 3 numbers", t.id);
      t.up = {up[0], up[1], up[2]};
      RETEX_CHECK_INPUT(std::isfinite(cv::norm(t.up)) && cv::norm(t.up) > 1e-12, subject,
                        "groups.json: 'up' of group {} is zero or not finite", t.id);
      t.texels_per_unit = g.at("texels_per_unit").get<double>();
      RETEX_CHECK_INPUT(std::isfinite(t.texels_per_unit) && t.texels_per_unit > 0, subject,
                        "groups.json: texels_per_unit of group {} must be > 0", t.id);
      t.plain = g.contains("plain_color") && !g["plain_color"].is_null();
      t.rotation_deg = g.value("texture_rotation_degrees", 0.0);
      t.forward_rotation_deg = g.value("texture_rotation_forward_degrees", 0.0);
      RETEX_CHECK_INPUT(std::isfinite(t.rotation_deg) && std::isfinite(t.forward_rotation_deg), subject,
                        "groups.json: texture rotations of group {} must be finite", t.id);
      const int index = int(out.groups.size());
      for (const std::string& name : t.parts) {
        const int p = out.shape.findPart(name);
        RETEX_CHECK_INPUT(p >= 0, subject, "groups.json: group {} names part '{}' that shape.obj does not have", t.id,
                          name);
        out.group_of_part[size_t(p)] = index;
      }
      out.groups.push_back(std::move(t));
    }
  } catch (const json::exception& e) {
    throw InvalidInput(fmt::format("groups.json is malformed: {}", e.what()), subject);
  } catch (const InvalidInput& e) {
    if (e.subject() == subject) throw;
    throw InvalidInput(e.message(), subject);
  }
  const std::vector<size_t> faces = out.shape.partFaceCounts();
  for (int p = 0; p < out.shape.partCount(); ++p)
    RETEX_CHECK_INPUT(out.group_of_part[size_t(p)] >= 0 || faces[size_t(p)] == 0, subject,
                      "part '{}' of shape.obj is in no material group", out.shape.part_names[size_t(p)]);
  for (int& g : out.group_of_part)
    if (g < 0) g = 0;  // a part without faces: never drawn
  out.up = out.groups[0].up / cv::norm(out.groups[0].up);
  out.texels_per_unit = out.groups[0].texels_per_unit;
  for (const GroupTexture& g : out.groups)
    if (cv::norm(g.up / cv::norm(g.up) - out.up) > 1e-6)
      log().warn("the material groups have different up directions; group 0's is used for every mesh");
  return out;
}

std::vector<char> inwardWoundParts(const io::Mesh& mesh) {
  const int P = mesh.partCount();
  // per face: its part, centroid and twice its area along the winding normal
  struct FaceGeom {
    int part;
    cv::Vec3d c, n2;
  };
  std::vector<FaceGeom> faces;
  faces.reserve(mesh.tri.n_faces());
  std::vector<cv::Vec3d> centroid(size_t(P), cv::Vec3d(0, 0, 0));
  std::vector<double> area(size_t(P), 0.0);
  for (auto f : mesh.tri.faces()) {
    const int k = mesh.partOf(f);
    if (k < 0 || k >= P) continue;
    std::vector<cv::Vec3d> p;
    for (auto v : f.vertices()) {
      const auto q = mesh.tri.point(v);
      p.push_back({q[0], q[1], q[2]});
    }
    const FaceGeom g{k, (p[0] + p[1] + p[2]) / 3.0, (p[1] - p[0]).cross(p[2] - p[0])};
    const double a = 0.5 * cv::norm(g.n2);
    centroid[size_t(k)] += a * g.c;
    area[size_t(k)] += a;
    faces.push_back(g);
  }
  for (int k = 0; k < P; ++k)
    if (area[size_t(k)] > 0) centroid[size_t(k)] /= area[size_t(k)];
  std::vector<double> signed_sum(size_t(P), 0.0), abs_sum(size_t(P), 0.0);
  for (const FaceGeom& g : faces) {
    const double s = 0.5 * g.n2.dot(g.c - centroid[size_t(g.part)]);
    signed_sum[size_t(g.part)] += s;
    abs_sum[size_t(g.part)] += std::abs(s);
  }
  std::vector<char> out(size_t(P), 0);
  for (int k = 0; k < P; ++k) out[size_t(k)] = abs_sum[size_t(k)] > 0 && signed_sum[size_t(k)] < -0.5 * abs_sum[size_t(k)];
  return out;
}

std::vector<PartMatch> matchParts(const io::Mesh& source, const std::vector<int>& group_of_source_part,
                                  const io::Mesh& target) {
  RETEX_CHECK_INPUT(target.faceCount() > 0, "shape", "the mesh has no faces");
  RETEX_CHECK_INPUT(source.faceCount() > 0, "from", "the transfer's shape has no faces");
  RETEX_CHECK_ARG(int(group_of_source_part.size()) == source.partCount(), "group_of_source_part",
                  "needs one group per source part");
  const std::vector<PartBox> sb = partBoxes(source), tb = partBoxes(target);
  int largest = 0;
  for (int p = 0; p < source.partCount(); ++p)
    if (sb[size_t(p)].area > sb[size_t(largest)].area) largest = p;
  std::vector<PartMatch> out;
  for (int p = 0; p < target.partCount(); ++p) {
    PartMatch m;
    m.part = p;
    const std::string& name = target.part_names[size_t(p)];
    int s = -1;
    for (int q = 0; q < source.partCount() && s < 0; ++q)
      if (source.part_names[size_t(q)] == name && !sb[size_t(q)].empty) s = q;
    for (int q = 0; q < source.partCount() && s < 0; ++q)
      if (lower(source.part_names[size_t(q)]) == lower(name) && !sb[size_t(q)].empty) s = q;
    if (s >= 0) {
      m.by = "name";
    } else if (tb[size_t(p)].empty) {
      s = largest;
      m.by = "largest";
    } else {
      double best = std::numeric_limits<double>::infinity();
      for (int q = 0; q < source.partCount(); ++q) {
        if (sb[size_t(q)].empty) continue;
        const double d = cv::norm(tb[size_t(p)].center - sb[size_t(q)].center) +
                         cv::norm(tb[size_t(p)].extent - sb[size_t(q)].extent);
        if (d < best) {
          best = d;
          s = q;
        }
      }
      m.by = "position";
      m.distance = best;
    }
    m.source_part = s;
    m.group = group_of_source_part[size_t(s)];
    out.push_back(m);
  }
  return out;
}

PropagateResult propagateToShape(cl::Context& ctx, const TransferOutput& from, const io::Mesh& mesh_in,
                                 const std::string& name, const PropagateOptions& options, const fs::path& out_dir) {
  options.check();
  Summary summary("propagate");
  Stopwatch total, sw;
  PropagateResult r;
  r.name = name;
  RETEX_CHECK_INPUT(mesh_in.faceCount() > 0, "shape", "mesh '{}' has no faces", name);
  if (mesh_in.partCount() == 1 && from.shape.partCount() > 1)
    log().warn("mesh '{}' has no part segmentation: all of it takes one material group", name);

  // 1. match
  r.parts = matchParts(from.shape, from.group_of_part, mesh_in);
  summary.addTiming("match", sw.ms());

  // 2. parameterize
  sw.reset();
  const double scale = options.absolute_scale ? 1.0
                                              : geom::boundingSphere(from.shape).radius /
                                                    std::max(1e-12, geom::boundingSphere(mesh_in).radius);
  geom::UvChartOptions uo;
  uo.texels_per_unit = from.texels_per_unit * scale;
  uo.up = from.up;
  uo.seed = options.seed;
  uo.part_rotation_deg.assign(size_t(mesh_in.partCount()), 0.0);
  uo.part_forward_rotation_deg.assign(size_t(mesh_in.partCount()), 0.0);
  for (const PartMatch& m : r.parts) {
    uo.part_rotation_deg[size_t(m.part)] = from.groups[size_t(m.group)].rotation_deg;
    uo.part_forward_rotation_deg[size_t(m.part)] = from.groups[size_t(m.group)].forward_rotation_deg;
  }
  uo.part_mirror = inwardWoundParts(mesh_in);  // M has no photo: the winding against the part's own centroid
  io::Mesh uv_mesh = mesh_in;
  const geom::UvAtlas atlas = chartsThatFit(uv_mesh, uo);
  r.texels_per_unit = atlas.texels_per_unit;
  r.atlas_width = atlas.width;
  r.atlas_height = atlas.height;
  r.charts = int(atlas.charts.size());
  summary.addTiming("uv_charts", sw.ms());

  // 3. atlas
  sw.reset();
  std::vector<int> group_of_part(size_t(uv_mesh.partCount()), 0);
  for (const PartMatch& m : r.parts) group_of_part[size_t(m.part)] = m.group;
  std::vector<cv::Mat> textures;
  for (const GroupTexture& g : from.groups) textures.push_back(g.texture);
  const cv::Mat atlas_image = buildAtlas(atlas, group_of_part, textures, uo.margin);
  summary.addTiming("atlas", sw.ms());

  // 4. outputs
  sw.reset();
  ensureDirectory(out_dir / "renders");
  geom::exportTexturedShape(out_dir, uv_mesh, atlas_image, from.up);
  const geom::DeviceMesh dm = geom::DeviceMesh::upload(ctx, uv_mesh);
  const geom::Camera cam = geom::reframedCamera(from.camera, from.shape, uv_mesh);
  geom::TexturedOptions lit;
  lit.shading = geom::TexturedShading::light;
  io::writeImage(out_dir / "renders" / "estimated_view.png", geom::renderTextured(ctx, dm, cam, atlas_image, lit));
  io::writeImage(out_dir / "renders" / "novel_view.png",
                 geom::renderTextured(ctx, dm, geom::novelViewCamera(uv_mesh, from.camera.width, from.camera.height, from.up),
                                      atlas_image, lit));
  geom::writeCamera(out_dir / "camera.json", cam);
  json parts = json::array();
  for (const PartMatch& m : r.parts)
    parts.push_back({{"part", uv_mesh.part_names[size_t(m.part)]},
                     {"group", from.groups[size_t(m.group)].id},
                     {"texture", from.groups[size_t(m.group)].file},
                     {"matched_part", from.shape.part_names[size_t(m.source_part)]},
                     {"by", m.by},
                     {"distance", m.distance},
                     {"mirrored", uo.part_mirror[size_t(m.part)] != 0}});
  writeFileAtomic(out_dir / "parts.json", json{{"parts", parts}}.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
  summary.addTiming("write", sw.ms());

  json& j = summary.json();
  j["name"] = name;
  j["from"] = from.dir.string();
  j["parts"] = parts;
  j["options"] = {{"absolute_scale", options.absolute_scale}, {"seed", options.seed}, {"up", vec3Json(from.up)}};
  j["figures"] = {{"texels_per_unit", atlas.texels_per_unit},
                  {"source_texels_per_unit", from.texels_per_unit},
                  {"scale", scale},
                  {"atlas_width", atlas.width},
                  {"atlas_height", atlas.height},
                  {"uv_charts", atlas.charts.size()},
                  {"mean_angle_distortion", atlas.meanAngleDistortion()},
                  {"mean_area_distortion", atlas.meanAreaDistortion()},
                  {"faces", uv_mesh.faceCount()}};
  j["camera"] = geom::cameraToJson(cam);
  summary.addTiming("total", total.ms());
  summary.write(out_dir / "summary.json");
  r.summary = j;
  return r;
}

json runPropagate(cl::Context& ctx, const TransferOutput& from, const std::vector<NamedMesh>& meshes,
                  const PropagateOptions& options, const fs::path& out_root) {
  options.check();
  RETEX_CHECK_INPUT(!meshes.empty(), "shapes", "no mesh to propagate to");
  std::set<std::string> names;
  for (const NamedMesh& m : meshes) {
    RETEX_CHECK_INPUT(!m.name.empty() && m.name.find('/') == std::string::npos && m.name != "." && m.name != "..",
                      "shapes", "'{}' is not a usable output name", m.name);
    RETEX_CHECK_INPUT(names.insert(m.name).second, "shapes", "two meshes would write to the same folder '{}'", m.name);
    RETEX_CHECK_INPUT(m.mesh && m.mesh->faceCount() > 0, "shapes", "mesh '{}' has no faces", m.source);
  }
  StagedDir staged(out_root, "output", "summary.json", options.clean_output);
  // Adding to a previous output: its other meshes' folders stay, and so do their entries
  // in the listing (a mesh written again is listed once, with its new figures).
  json list = json::array();
  if (staged.mergesIntoPrevious()) {
    json previous;
    try {
      previous = json::parse(readFile(staged.finalPath() / "summary.json"));
    } catch (const std::exception&) {
      previous = json::object();
    }
    if (previous.is_object() && previous.value("command", "") == "propagate" && previous.contains("meshes") &&
        previous["meshes"].is_array())
      for (const json& m : previous["meshes"])
        if (m.is_object() && m.contains("name") && m["name"].is_string() && m.contains("folder") &&
            m["folder"].is_string() && !names.count(m["name"].get<std::string>()) &&
            fs::is_directory(staged.finalPath() / m["folder"].get<std::string>()))
          list.push_back(m);
  }
  const fs::path tmp = staged.create();
  Stopwatch total;
  Progress progress("propagate", meshes.size());
  for (const NamedMesh& m : meshes) {
    const PropagateResult r = propagateToShape(ctx, from, *m.mesh, m.name, options, tmp / m.name);
    list.push_back({{"name", m.name},
                    {"source", m.source},
                    {"folder", m.name},
                    {"parts", r.summary["parts"]},
                    {"texels_per_unit", r.texels_per_unit},
                    {"total_ms", r.summary["timings_ms"]["total"]}});
    progress.advance();
  }
  progress.finish();
  Summary summary("propagate");
  summary.json()["from"] = from.dir.string();
  summary.json()["meshes"] = list;
  summary.json()["device"] = deviceSummary(ctx);
  summary.addTiming("total", total.ms());
  summary.write(tmp / "summary.json");
  staged.commit();
  return summary.json();
}

}  // namespace retex::transfer
