// Shape -> shape transfer (propagate.h): loading a transfer output, part matching by name
// and by position/size, orientation and texel scale of the new UVs, the output layout,
// and bad inputs (nothing written).
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "geom/camera.h"
#include "geom/views.h"
#include "io/export.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "pipelines/transfer/propagate.h"
#include "pipelines/transfer/transfer_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

using nlohmann::json;

const cv::Vec3f kLegColor{0.2f, 0.1f, 0.05f};

// Horizontal stripes (rows alternate every 8 px) in two colours.
cv::Mat stripes(int n) {
  cv::Mat t(n, n, CV_32FC3);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) t.at<cv::Vec3f>(y, x) = (y / 8) % 2 ? cv::Vec3f(0.9f, 0.8f, 0.1f) : cv::Vec3f(0.1f, 0.3f, 0.9f);
  return t;
}

// A transfer output as runTransfer writes it, for the chair of transfer_fixtures.h: group 0
// = seat + back (stripes), group 1 = the legs (plain colour), 100 texels per unit, Z up.
fs::path writeTransferOutput(const fs::path& dir) {
  ensureDirectory(dir / "textures");
  const io::Mesh chair = chairMesh();
  io::exportObj(dir / "shape.obj", chair, io::defaultMaterials(chair));
  geom::ViewOptions vo;
  vo.width = vo.height = 96;
  vo.up = {0, 0, 1};
  geom::writeCamera(dir / "camera.json", geom::viewCamera(chair, 17, vo));
  io::writeImage(dir / "textures" / "group_0.png", stripes(64));
  io::writeImage(dir / "textures" / "group_1.png", cv::Mat(16, 16, CV_32FC3, cv::Scalar(kLegColor[0], kLegColor[1], kLegColor[2])));
  json groups = json::array();
  groups.push_back({{"id", 0}, {"texture", "group_0.png"}, {"parts", {"seat", "back"}}, {"up", {0, 0, 1}},
                    {"texels_per_unit", 100.0}, {"plain_color", nullptr}});
  groups.push_back({{"id", 1}, {"texture", "group_1.png"}, {"parts", {"leg_a", "leg_b", "leg_c", "leg_d"}},
                    {"up", {0, 0, 1}}, {"texels_per_unit", 100.0}, {"plain_color", {kLegColor[0], kLegColor[1], kLegColor[2]}}});
  writeFileAtomic(dir / "textures" / "groups.json", json{{"groups", groups}}.dump(2));
  writeFileAtomic(dir / "summary.json", "{}");
  return dir;
}

io::Mesh transformed(const io::Mesh& m, const cv::Vec3f& scale, const std::vector<std::string>& names = {}) {
  io::Mesh out = m;
  for (auto v : out.tri.vertices()) {
    auto p = out.tri.point(v);
    out.tri.set_point(v, {p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]});
  }
  if (!names.empty()) out.part_names = names;
  out.updateNormals();
  return out;
}

// Area-weighted mean angle (degrees) between the UV image of the 3D up (projected into each
// face) and +v, over the faces of `part` that are within 60° of vertical; UVs are scaled to
// texels by the atlas size (w, h) first (angles in normalized UV space are not texel angles).
double upErrorDeg(const io::Mesh& m, int part, const cv::Vec3d& up, double aw = 1, double ah = 1) {
  double sum = 0, area = 0;
  for (auto f : m.tri.faces()) {
    if (m.partOf(f) != part) continue;
    std::vector<cv::Vec3d> p;
    std::vector<cv::Vec2d> uv;
    for (auto h : f.halfedges()) {
      const auto q = m.tri.point(m.tri.to_vertex_handle(h));
      const auto t = m.tri.texcoord2D(h);
      p.push_back({q[0], q[1], q[2]});
      uv.push_back({t[0] * aw, t[1] * ah});
    }
    const cv::Vec3d e1 = p[1] - p[0], e2 = p[2] - p[0], n = e1.cross(e2);
    const double a = 0.5 * cv::norm(n);
    if (a < 1e-12 || std::abs(n.dot(up)) / cv::norm(n) > 0.5) continue;
    // Express the projected up in the (e1, e2) basis, map it by the UV edge vectors.
    const cv::Vec3d nu = n / cv::norm(n), upp = up - nu * up.dot(nu);
    const cv::Matx22d G(e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2));
    const cv::Vec2d c = G.inv() * cv::Vec2d(upp.dot(e1), upp.dot(e2));
    const cv::Vec2d d = c[0] * (uv[1] - uv[0]) + c[1] * (uv[2] - uv[0]);
    if (cv::norm(d) < 1e-12) continue;
    sum += a * std::acos(std::clamp(d[1] / cv::norm(d), -1.0, 1.0)) * 180.0 / M_PI;
    area += a;
  }
  return area > 0 ? sum / area : 0;
}

json readJson(const fs::path& p) {
  std::ifstream in(p);
  REQUIRE(in.good());
  return json::parse(in);
}

}  // namespace

TEST_CASE("propagate: a transfer output loads with its groups", "[pipeline]") {
  const fs::path dir = writeTransferOutput(freshTempDir("propagate_load") / "from");
  const transfer::TransferOutput from = transfer::loadTransferOutput(dir);
  REQUIRE(from.groups.size() == 2);
  CHECK(from.shape.partCount() == 6);
  CHECK(from.group_of_part == std::vector<int>{0, 0, 1, 1, 1, 1});
  CHECK(from.texels_per_unit == Approx(100));
  CHECK(cv::norm(from.up - cv::Vec3d(0, 0, 1)) < 1e-9);
  CHECK(from.groups[0].texture.size() == cv::Size(64, 64));
}

TEST_CASE("propagate: parts match by name, else by position and size", "[pipeline]") {
  const io::Mesh chair = chairMesh();
  const std::vector<int> groups{0, 0, 1, 1, 1, 1};
  // Same names, bigger: every part by name.
  const auto by_name = transfer::matchParts(chair, groups, transformed(chair, {2, 2, 2}));
  for (const auto& m : by_name) {
    CHECK(m.by == "name");
    CHECK(m.source_part == m.part);
  }
  // Other names (and case), stretched: seat -> seat, back -> back, legs -> legs, by position.
  const io::Mesh renamed =
      transformed(chair, {1.3f, 0.9f, 1.1f}, {"Cushion", "Rest", "f1", "f2", "f3", "f4"});
  const auto by_pos = transfer::matchParts(chair, groups, renamed);
  for (const auto& m : by_pos) {
    CAPTURE(m.part, m.source_part, m.distance);
    CHECK(m.by == "position");
    CHECK(m.source_part == m.part);  // the nearest part in the normalized frame is the same part
  }
  // Case-insensitive names win over positions.
  const auto ci = transfer::matchParts(chair, groups, transformed(chair, {1, 1, 1}, {"SEAT", "Back", "x", "y", "z", "w"}));
  CHECK(ci[0].by == "name");
  CHECK(ci[1].by == "name");
  CHECK(ci[2].by == "position");
}

TEST_CASE("propagate: meshes get oriented, scaled UVs and the groups' textures, layout", "[pipeline]") {
  auto& ctx = testContext();
  const fs::path root = freshTempDir("propagate_run");
  const transfer::TransferOutput from = transfer::loadTransferOutput(writeTransferOutput(root / "from"));
  const io::Mesh big = transformed(chairMesh(), {2, 2, 2});
  const io::Mesh renamed = transformed(chairMesh(), {1.3f, 0.9f, 1.1f}, {"cushion", "rest", "f1", "f2", "f3", "f4"});
  const json j = transfer::runPropagate(ctx, from, {{"big", "big.obj", &big}, {"renamed", "renamed.obj", &renamed}},
                                        {}, root / "out");
  REQUIRE(j["meshes"].size() == 2);
  for (const char* name : {"big", "renamed"}) {
    const fs::path d = root / "out" / name;
    for (const char* f : {"shape.glb", "shape.obj", "shape.mtl", "parts.json", "summary.json", "camera.json",
                          "renders/estimated_view.png", "renders/novel_view.png"})
      CHECK(fs::exists(d / f));
    // The mesh as written has UVs with the back's up along +v.
    const io::Mesh out = io::readMesh(d / "shape.obj");
    REQUIRE(out.has_uvs);
    CAPTURE(name);
    CHECK(upErrorDeg(out, 1, {0, 0, 1}) < 5.0);
    CHECK(upErrorDeg(out, 1, {1, 0, 0}) > 45.0);  // the measure tells directions apart
    // The estimated view shows the mesh: the render is not empty.
    const cv::Mat r = io::readImage(d / "renders" / "estimated_view.png", {4, true});
    std::vector<cv::Mat> ch;
    cv::split(r, ch);
    CHECK(cv::countNonZero(ch[3] > 0.5f) > 0.05 * r.total());
  }
  CHECK(fs::exists(root / "out" / "summary.json"));
  // Object-relative texel scale: twice the size, half the texels per unit.
  const json big_summary = readJson(root / "out" / "big" / "summary.json");
  CHECK(big_summary["figures"]["texels_per_unit"].get<double>() == Approx(50).epsilon(1e-6));
  // The legs' atlas texels carry the legs' plain colour, the seat's the stripes.
  const json parts = readJson(root / "out" / "renamed" / "parts.json")["parts"];
  CHECK(parts[0]["group"] == 0);
  CHECK(parts[2]["group"] == 1);
  const cv::Mat leg_png = io::readImage(root / "out" / "renamed" / "shape_f1.png", {3, false});
  const io::Mesh out = io::readMesh(root / "out" / "renamed" / "shape.obj");
  int leg_texels = 0, leg_ok = 0;
  for (auto f : out.tri.faces()) {
    if (out.partOf(f) != 2) continue;
    cv::Vec2d c(0, 0);
    for (auto h : f.halfedges()) c += cv::Vec2d(out.tri.texcoord2D(h)[0], out.tri.texcoord2D(h)[1]) / 3.0;
    const int x = std::clamp(int(c[0] * leg_png.cols), 0, leg_png.cols - 1);
    const int y = std::clamp(int((1 - c[1]) * leg_png.rows), 0, leg_png.rows - 1);
    ++leg_texels;
    leg_ok += cv::norm(leg_png.at<cv::Vec3f>(y, x) - kLegColor) < 0.03;
  }
  CHECK(leg_texels > 0);
  CHECK(leg_ok == leg_texels);
  // A re-run into the previous output replaces what it writes and keeps the other meshes
  // (issue 18); the summary lists both. clean_output empties it first.
  transfer::runPropagate(ctx, from, {{"big", "big.obj", &big}}, {}, root / "out");
  CHECK(fs::exists(root / "out" / "big"));
  CHECK(fs::exists(root / "out" / "renamed"));
  {
    std::set<std::string> listed;
    const json summary = readJson(root / "out" / "summary.json");  // (a named object: the range-for must not outlive it)
    for (const auto& m : summary["meshes"]) listed.insert(m["name"].get<std::string>());
    CHECK(listed == std::set<std::string>{"big", "renamed"});
  }
  transfer::PropagateOptions clean;
  clean.clean_output = true;
  transfer::runPropagate(ctx, from, {{"big", "big.obj", &big}}, clean, root / "out");
  CHECK(fs::exists(root / "out" / "big"));
  CHECK_FALSE(fs::exists(root / "out" / "renamed"));
}

TEST_CASE("propagate: a group's texture rotation carries over to the new mesh", "[pipeline]") {
  auto& ctx = testContext();
  const fs::path root = freshTempDir("propagate_rotation");
  const fs::path dir = writeTransferOutput(root / "from");
  json g = readJson(dir / "textures" / "groups.json");
  g["groups"][0]["texture_rotation_degrees"] = 40.0;
  writeFileAtomic(dir / "textures" / "groups.json", g.dump(2));
  const transfer::TransferOutput from = transfer::loadTransferOutput(dir);
  CHECK(from.groups[0].rotation_deg == Approx(40));
  const io::Mesh m = transformed(chairMesh(), {1.2f, 1.0f, 1.0f});
  transfer::runPropagate(ctx, from, {{"m", "m.obj", &m}}, {}, root / "out");
  const io::Mesh out = io::readMesh(root / "out" / "m" / "shape.obj");
  const json fig = readJson(root / "out" / "m" / "summary.json")["figures"];
  const double w = fig["atlas_width"].get<double>(), h = fig["atlas_height"].get<double>();
  // The back's up now lies 40° from +v (and the legs, group 1, keep it along +v).
  CHECK(upErrorDeg(out, 1, {0, 0, 1}, w, h) == Approx(40).margin(1));
  CHECK(upErrorDeg(out, 2, {0, 0, 1}, w, h) < 1);
}

TEST_CASE("propagate: parts wound inward are found (and mirrored) without a photo", "[pipeline]") {
  const io::Mesh chair = chairMesh({"seat", "leg_b"});
  const std::vector<char> in = transfer::inwardWoundParts(chair);
  REQUIRE(in.size() == chair.part_names.size());
  for (size_t p = 0; p < in.size(); ++p) {
    CAPTURE(chair.part_names[p]);
    CHECK(in[p] == (chair.part_names[p] == "seat" || chair.part_names[p] == "leg_b" ? 1 : 0));
  }
  // A flat (one-sided) part cannot tell: never mirrored.
  io::MeshData d;
  d.part_names = {"sheet"};
  d.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  d.addFace({2, 1, 0}, 0);
  d.addFace({3, 2, 0}, 0);
  CHECK(transfer::inwardWoundParts(io::buildMesh(d, {}, "sheet"))[0] == 0);
}

TEST_CASE("propagate: bad inputs are InvalidInput and write nothing", "[pipeline]") {
  auto& ctx = testContext();
  const fs::path root = freshTempDir("propagate_bad");
  const fs::path from_dir = writeTransferOutput(root / "from");
  const transfer::TransferOutput from = transfer::loadTransferOutput(from_dir);
  auto subjectOf = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const InvalidInput& e) {
      return e.subject();
    }
    return std::string("no error");
  };
  // Not a transfer output; a group naming a part the shape does not have; corrupt JSON.
  CHECK(subjectOf([&] { transfer::loadTransferOutput(root / "nothing"); }) == "from");
  ensureDirectory(root / "empty");
  CHECK(subjectOf([&] { transfer::loadTransferOutput(root / "empty"); }) == "from");
  const fs::path bad = writeTransferOutput(root / "bad");
  writeFileAtomic(bad / "textures" / "groups.json",
                  R"({"groups": [{"id": 0, "texture": "group_0.png", "parts": ["wing"], "up": [0,0,1], "texels_per_unit": 10}]})");
  CHECK(subjectOf([&] { transfer::loadTransferOutput(bad); }) == "from");
  writeFileAtomic(bad / "textures" / "groups.json", "{ not json");
  CHECK(subjectOf([&] { transfer::loadTransferOutput(bad); }) == "from");
  // Duplicate names, and an output folder that is not a previous output.
  const io::Mesh chair = chairMesh();
  CHECK(subjectOf([&] {
          transfer::runPropagate(ctx, from, {{"a", "x/a.obj", &chair}, {"a", "y/a.obj", &chair}}, {}, root / "o1");
        }) == "shapes");
  CHECK_FALSE(fs::exists(root / "o1"));
  ensureDirectory(root / "busy");
  writeFileAtomic(root / "busy" / "keep.txt", "mine");
  CHECK(subjectOf([&] { transfer::runPropagate(ctx, from, {{"a", "a.obj", &chair}}, {}, root / "busy"); }) == "output");
  CHECK(fs::exists(root / "busy" / "keep.txt"));
  CHECK_FALSE(fs::exists(root / "busy" / "a"));
  // An empty mesh.
  io::Mesh empty;
  CHECK(subjectOf([&] { transfer::runPropagate(ctx, from, {{"e", "e.obj", &empty}}, {}, root / "o2"); }) == "shapes");
  CHECK_FALSE(fs::exists(root / "o2"));
}

}  // namespace retex::test
