#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <tiny_gltf.h>

#include "io/export.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "io_test_util.h"
#include "support/test_support.h"

using namespace retex;
using namespace retex::io;
using retex::test::cubeMesh;
using retex::test::freshTempDir;
using retex::test::readBytes;

namespace {

// Materials for the cube: "caps" textured (red left half, blue right half), "sides" plain green.
std::vector<Material> cubeMaterials() {
  std::vector<Material> mats(2);
  mats[0].name = "Cap Paint";  // whitespace is replaced on export
  mats[0].texture = cv::Mat(8, 16, CV_32FC3, cv::Scalar(1, 0, 0));
  mats[0].texture(cv::Rect(8, 0, 8, 8)).setTo(cv::Scalar(0, 0, 1));
  mats[1].name = "Sides";
  mats[1].base_color = cv::Vec4f(0.2f, 0.8f, 0.3f, 1.0f);
  return mats;
}

struct Loaded {
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
};

Loaded loadGlb(const fs::path& path) {
  Loaded l;
  tinygltf::TinyGLTF loader;
  l.ok = loader.LoadBinaryFromFile(&l.model, &l.err, &l.warn, path.string());
  return l;
}

// Float view of an accessor (tightly packed FLOAT data).
std::vector<float> floats(const tinygltf::Model& m, int accessor) {
  const auto& acc = m.accessors[static_cast<size_t>(accessor)];
  const auto& view = m.bufferViews[static_cast<size_t>(acc.bufferView)];
  const auto& buf = m.buffers[static_cast<size_t>(view.buffer)];
  REQUIRE(acc.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT);
  const size_t comps = static_cast<size_t>(tinygltf::GetNumComponentsInType(static_cast<uint32_t>(acc.type)));
  std::vector<float> out(acc.count * comps);
  REQUIRE(view.byteOffset + acc.byteOffset + out.size() * 4 <= buf.data.size());
  std::memcpy(out.data(), buf.data.data() + view.byteOffset + acc.byteOffset, out.size() * 4);
  return out;
}

std::vector<uint32_t> indices(const tinygltf::Model& m, int accessor) {
  const auto& acc = m.accessors[static_cast<size_t>(accessor)];
  const auto& view = m.bufferViews[static_cast<size_t>(acc.bufferView)];
  const auto& buf = m.buffers[static_cast<size_t>(view.buffer)];
  REQUIRE(acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
  std::vector<uint32_t> out(acc.count);
  std::memcpy(out.data(), buf.data.data() + view.byteOffset + acc.byteOffset, out.size() * 4);
  return out;
}

// The set of (u, 1 - v) pairs the mesh's part uses, for comparing with glTF UVs.
std::set<std::pair<float, float>> flippedUvs(const Mesh& mesh, int part) {
  std::set<std::pair<float, float>> out;
  for (auto f : mesh.tri.faces()) {
    if (mesh.partOf(f) != part) continue;
    for (auto h : mesh.tri.fh_range(f)) out.insert({mesh.tri.texcoord2D(h)[0], 1.0f - mesh.tri.texcoord2D(h)[1]});
  }
  return out;
}

void checkGlb(const fs::path& path, const Mesh& mesh, const std::vector<Material>& mats) {
  const Loaded l = loadGlb(path);
  INFO("err: " << l.err << " warn: " << l.warn);
  REQUIRE(l.ok);
  CHECK(l.err.empty());
  CHECK(l.warn.empty());
  const tinygltf::Model& m = l.model;
  CHECK(m.asset.version == "2.0");
  REQUIRE(m.scenes.size() == 1);
  REQUIRE(m.nodes.size() == 1);
  CHECK(m.nodes[0].mesh == 0);
  REQUIRE(m.meshes.size() == 1);
  REQUIRE(m.materials.size() == mats.size());
  for (const auto& view : m.bufferViews) CHECK(view.byteOffset % 4 == 0);

  const auto counts = mesh.partFaceCounts();
  size_t non_empty = 0;
  for (size_t c : counts) non_empty += c > 0;
  REQUIRE(m.meshes[0].primitives.size() == non_empty);
  for (const auto& prim : m.meshes[0].primitives) {
    CHECK(prim.mode == TINYGLTF_MODE_TRIANGLES);
    const int part = prim.material;
    REQUIRE(part >= 0);
    CAPTURE(part);
    const int pos = prim.attributes.at("POSITION");
    const auto& pacc = m.accessors[static_cast<size_t>(pos)];
    const size_t nv = pacc.count;
    // Index count = 3 x faces of the part; every index addresses a vertex.
    const auto idx = indices(m, prim.indices);
    CHECK(idx.size() == 3 * counts[static_cast<size_t>(part)]);
    CHECK(*std::max_element(idx.begin(), idx.end()) < nv);
    // POSITION min/max match the positions.
    REQUIRE(pacc.minValues.size() == 3);
    REQUIRE(pacc.maxValues.size() == 3);
    const auto p = floats(m, pos);
    for (int c = 0; c < 3; ++c) {
      float lo = 1e30f, hi = -1e30f;
      for (size_t i = 0; i < nv; ++i) {
        lo = std::min(lo, p[i * 3 + c]);
        hi = std::max(hi, p[i * 3 + c]);
      }
      CHECK(pacc.minValues[c] == lo);
      CHECK(pacc.maxValues[c] == hi);
    }
    if (prim.attributes.count("NORMAL")) {
      CHECK(m.accessors[static_cast<size_t>(prim.attributes.at("NORMAL"))].count == nv);
      const auto n = floats(m, prim.attributes.at("NORMAL"));
      for (size_t i = 0; i < nv; ++i) {
        CHECK(std::sqrt(n[3 * i] * n[3 * i] + n[3 * i + 1] * n[3 * i + 1] + n[3 * i + 2] * n[3 * i + 2]) ==
              Approx(1.0f).margin(1e-5));
      }
    }
    if (mesh.has_uvs) {
      REQUIRE(prim.attributes.count("TEXCOORD_0"));
      CHECK(m.accessors[static_cast<size_t>(prim.attributes.at("TEXCOORD_0"))].count == nv);
      const auto t = floats(m, prim.attributes.at("TEXCOORD_0"));
      std::set<std::pair<float, float>> got;
      for (size_t i = 0; i < nv; ++i) got.insert({t[2 * i], t[2 * i + 1]});
      CHECK(got == flippedUvs(mesh, part));
    } else {
      CHECK(prim.attributes.count("TEXCOORD_0") == 0);
    }
  }
  for (size_t i = 0; i < mats.size(); ++i) {
    const auto& gm = m.materials[i];
    CHECK(gm.pbrMetallicRoughness.metallicFactor == 0.0);
    CHECK(gm.pbrMetallicRoughness.roughnessFactor == 1.0);
    for (int c = 0; c < 4; ++c) CHECK(gm.pbrMetallicRoughness.baseColorFactor[c] == Approx(mats[i].base_color[c]));
    if (mats[i].texture.empty()) {
      CHECK(gm.pbrMetallicRoughness.baseColorTexture.index == -1);
    } else {
      const int tex = gm.pbrMetallicRoughness.baseColorTexture.index;
      REQUIRE(tex >= 0);
      const auto& image = m.images[static_cast<size_t>(m.textures[static_cast<size_t>(tex)].source)];
      CHECK(image.mimeType == "image/png");
      CHECK(image.bufferView >= 0);
      CHECK(image.width == mats[i].texture.cols);  // decoded by the loader
      CHECK(image.height == mats[i].texture.rows);
      CHECK(image.image.size() == size_t(image.width * image.height * image.component));
    }
  }
}

}  // namespace

TEST_CASE("exportGlb writes a valid glTF binary with one primitive per part", "[io][export][gltf]") {
  const auto dir = freshTempDir("export_glb");
  const Mesh cube = cubeMesh();
  const auto mats = cubeMaterials();
  exportGlb(dir / "cube.glb", cube, mats);
  checkGlb(dir / "cube.glb", cube, mats);
  const Loaded l = loadGlb(dir / "cube.glb");
  CHECK(l.model.materials[0].name == "Cap_Paint");
  CHECK(l.model.materials[1].name == "Sides");
  REQUIRE(l.model.images.size() == 1);
  // The embedded texture is RGB as given: left half red, right half blue.
  const auto& img = l.model.images[0];
  REQUIRE(img.component >= 3);
  const auto px = [&](int x, int y) { return &img.image[size_t((y * img.width + x) * img.component)]; };
  CHECK(int(px(1, 1)[0]) == 255);
  CHECK(int(px(1, 1)[2]) == 0);
  CHECK(int(px(12, 1)[2]) == 255);
  CHECK(int(px(12, 1)[0]) == 0);
  // Seams split vertices: 4 corners per quad in each part.
  for (const auto& prim : l.model.meshes[0].primitives) {
    const size_t nv = l.model.accessors[static_cast<size_t>(prim.attributes.at("POSITION"))].count;
    CHECK(nv == (prim.material == 0 ? 8u : 16u));
  }
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  CHECK(files == 1);
}

TEST_CASE("exportGlb without UVs or textures, and with an empty part", "[io][export][gltf]") {
  const auto dir = freshTempDir("export_glb_plain");
  Mesh cube = cubeMesh(false);
  cube.addPart("unused");
  const auto mats = defaultMaterials(cube);
  exportGlb(dir / "plain.glb", cube, mats);
  checkGlb(dir / "plain.glb", cube, mats);
  const Loaded l = loadGlb(dir / "plain.glb");
  CHECK(l.model.meshes[0].primitives.size() == 2);
  CHECK(l.model.images.empty());
  // Without UVs the 8 cube corners are shared within a part.
  CHECK(l.model.accessors[static_cast<size_t>(l.model.meshes[0].primitives[0].attributes.at("POSITION"))].count == 8);
}

TEST_CASE("exportGlb and exportObj reject mismatched materials", "[io][export]") {
  const auto dir = freshTempDir("export_bad");
  const Mesh cube = cubeMesh();
  std::vector<Material> one(1);
  REQUIRE_THROWS_AS(exportGlb(dir / "a.glb", cube, one), InvalidArgument);
  REQUIRE_THROWS_AS(exportObj(dir / "a.obj", cube, one), InvalidArgument);
  auto mats = cubeMaterials();
  mats[1].texture = cv::Mat(2, 2, CV_32FC2);
  REQUIRE_THROWS_AS(exportGlb(dir / "a.glb", cube, mats), InvalidArgument);
  ExportOptions opt;
  opt.png_compression = 12;
  REQUIRE_THROWS_AS(exportGlb(dir / "a.glb", cube, cubeMaterials(), opt), InvalidArgument);
  CHECK(fs::is_empty(dir));
}

TEST_CASE("exportObj writes OBJ + MTL + PNG that read back with parts and UVs", "[io][export][obj]") {
  const auto dir = freshTempDir("export_obj");
  const Mesh cube = cubeMesh();
  const auto mats = cubeMaterials();
  exportObj(dir / "model.obj", cube, mats);
  REQUIRE(fs::exists(dir / "model.mtl"));
  REQUIRE(fs::exists(dir / "model_Cap_Paint.png"));
  CHECK_FALSE(fs::exists(dir / "model_Sides.png"));  // untextured
  const std::string mtl = readBytes(dir / "model.mtl");
  CHECK(mtl.find("newmtl Cap_Paint\n") != std::string::npos);
  CHECK(mtl.find("map_Kd model_Cap_Paint.png\n") != std::string::npos);
  CHECK(mtl.find("newmtl Sides\n") != std::string::npos);
  CHECK(mtl.find("Kd 0.2 0.8 0.3\n") != std::string::npos);
  const std::string obj = readBytes(dir / "model.obj");
  CHECK(obj.find("mtllib model.mtl\n") != std::string::npos);
  CHECK(obj.find("usemtl Cap_Paint\n") != std::string::npos);

  const Mesh back = readMesh(dir / "model.obj");
  CHECK(back.part_names == cube.part_names);
  CHECK(back.partFaceCounts() == cube.partFaceCounts());
  CHECK(back.part_materials == std::vector<std::string>{"Cap_Paint", "Sides"});
  REQUIRE(back.has_uvs);
  for (auto f : cube.tri.faces()) {
    auto ha = cube.tri.fh_range(f).begin();
    auto hb = back.tri.fh_range(back.tri.face_handle(f.idx())).begin();
    for (int k = 0; k < 3; ++k, ++ha, ++hb) CHECK(cube.tri.texcoord2D(*ha) == back.tri.texcoord2D(*hb));
  }
  const cv::Mat tex = readImage(dir / "model_Cap_Paint.png");
  REQUIRE(tex.size() == mats[0].texture.size());
  CHECK(cv::norm(tex, mats[0].texture, cv::NORM_INF) == 0.0);
}

TEST_CASE("real meshes export to OBJ and GLB", "[io][export][data]") {
  RETEX_REQUIRE_DATA(data, "meshes/assimp/spider.obj");
  const auto dir = freshTempDir("export_spider");
  const Mesh spider = readMesh(data / "meshes/assimp/spider.obj");
  auto mats = defaultMaterials(spider);
  const cv::Mat tex = readImage(data / "meshes/assimp/SpiderTex.jpg");
  for (size_t i = 0; i < mats.size(); ++i) {
    if (spider.part_materials[i] == "Skin") mats[i].texture = tex;
  }
  exportGlb(dir / "spider.glb", spider, mats);
  checkGlb(dir / "spider.glb", spider, mats);
  exportObj(dir / "spider.obj", spider, mats);
  const Mesh back = readMesh(dir / "spider.obj");
  CHECK(back.part_names == spider.part_names);
  CHECK(back.faceCount() == spider.faceCount());
  CHECK(back.has_uvs);
}

namespace {
// Blender is not a build dependency: the Blender tests run where it is installed (or
// RETEX_BLENDER names it); "" (with a visible skip) otherwise.
std::string blenderCommand() {
  if (const char* env = std::getenv("RETEX_BLENDER"); env && *env) return env;
  if (retex::test::runCommand("command -v blender").exit_code == 0) return "blender";
  WARN("SKIPPED: blender not installed (apt-get install blender, or set RETEX_BLENDER)");
  return "";
}
}  // namespace

TEST_CASE("an exported GLB imports in Blender with its parts as materials and its UVs and texture",
          "[io][export][gltf][blender]") {
  const std::string blender = blenderCommand();
  if (blender.empty()) return;
  const auto dir = freshTempDir("export_blender");
  const Mesh cube = cubeMesh();
  exportGlb(dir / "cube.glb", cube, cubeMaterials());
  // Debian 12's Blender 3.4 glTF importer still uses np.bool, which numpy 1.24 removed.
  std::ofstream(dir / "check.py") << "import numpy as np\n"
                                     "if not hasattr(np, 'bool'): np.bool = bool\n"
                                     "import bpy, sys\n"
                                     "bpy.ops.wm.read_factory_settings(use_empty=True)\n"
                                     "res = bpy.ops.import_scene.gltf(filepath=sys.argv[-1])\n"
                                     "m = [o for o in bpy.context.scene.objects if o.type == 'MESH'][0].data\n"
                                     "print('RESULT', res.pop(), len(m.materials), len(m.uv_layers), len(bpy.data.images),"
                                     " len(m.polygons), flush=True)\n";
  auto r = retex::test::runCommand(blender + " -b --factory-startup -P '" + (dir / "check.py").string() + "' -- '" +
                                   (dir / "cube.glb").string() + "'");
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  auto at = r.out.find("RESULT ");
  REQUIRE(at != std::string::npos);
  std::istringstream line(r.out.substr(at + 7));
  std::string status;
  int materials = 0, uv_layers = 0, images = 0, polygons = 0;
  line >> status >> materials >> uv_layers >> images >> polygons;
  CHECK(status == "FINISHED");
  CHECK(materials == 2);
  CHECK(uv_layers == 1);
  CHECK(images == 1);
  CHECK(polygons == static_cast<int>(cube.faceCount()));
}

TEST_CASE("a Z-up chair exported as GLB stands in Blender (glTF is +Y up)", "[io][export][gltf][blender]") {
  const std::string blender = blenderCommand();
  if (blender.empty()) return;
  const auto dir = freshTempDir("export_blender_up");
  const Mesh chair = readMesh(retex::test::sourceDir() / "apps/retex/sample/pello_permissive/proxy.obj");
  const auto [lo, hi] = chair.bounds();
  REQUIRE(hi[2] - lo[2] > hi[0] - lo[0]);  // the sample chair is Z-up: tallest along z
  REQUIRE(hi[2] - lo[2] > hi[1] - lo[1]);
  ExportOptions eo;
  eo.up = {0, 0, 1};
  exportGlb(dir / "chair.glb", chair, defaultMaterials(chair), eo);
  std::ofstream(dir / "check.py") << "import numpy as np\n"
                                     "if not hasattr(np, 'bool'): np.bool = bool\n"
                                     "import bpy, sys\n"
                                     "from mathutils import Vector\n"
                                     "bpy.ops.wm.read_factory_settings(use_empty=True)\n"
                                     "bpy.ops.import_scene.gltf(filepath=sys.argv[-1])\n"
                                     "pts = [o.matrix_world @ Vector(c) for o in bpy.context.scene.objects"
                                     " if o.type == 'MESH' for c in o.bound_box]\n"
                                     "ext = [max(p[k] for p in pts) - min(p[k] for p in pts) for k in range(3)]\n"
                                     "print('EXTENT', ext[0], ext[1], ext[2], flush=True)\n";
  auto r = retex::test::runCommand(blender + " -b --factory-startup -P '" + (dir / "check.py").string() + "' -- '" +
                                   (dir / "chair.glb").string() + "'");
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  const auto at = r.out.find("EXTENT ");
  REQUIRE(at != std::string::npos);
  std::istringstream line(r.out.substr(at + 7));
  double ex = 0, ey = 0, ez = 0;
  line >> ex >> ey >> ez;
  // Blender is Z-up: the chair stands when its largest extent is along Blender's Z, and the
  // round trip gives back the mesh's own extents.
  CHECK(ez > ex);
  CHECK(ez > ey);
  CHECK(ex == Approx(hi[0] - lo[0]).epsilon(1e-4));
  CHECK(ey == Approx(hi[1] - lo[1]).epsilon(1e-4));
  CHECK(ez == Approx(hi[2] - lo[2]).epsilon(1e-4));
}
