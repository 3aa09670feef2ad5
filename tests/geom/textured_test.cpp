// Textured rendering: kernel vs twin, an analytic texel-for-texel plane, and the OBJ+MTL+PNG
// and .glb exports re-imported and re-rendered against the original atlas; the textured
// shape's export and preview cameras (textured_shape.h).
#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>
#include <tiny_gltf.h>

#include "core/error.h"
#include "geom/textured.h"
#include "geom/textured_shape.h"
#include "geom/views.h"
#include "io/export.h"
#include "io/image.h"
#include "io/mesh_io.h"
#include "mesh_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// The cube with its six sides laid out in a 3 x 2 atlas (cell = part, 5% margin inside each cell).
io::Mesh atlasCube() {
  io::Mesh m = cubeMesh(0.5f, {0.1f, 0.0f, -0.2f});
  for (auto f : m.tri.faces()) {
    const int p = m.partOf(f);
    const float cx = float(p % 3), cy = float(p / 3);
    for (auto h : m.tri.fh_range(f)) {
      const auto uv = m.tri.texcoord2D(h);
      m.tri.set_texcoord2D(h, {(cx + 0.05f + 0.9f * uv[0]) / 3.0f, (cy + 0.05f + 0.9f * uv[1]) / 2.0f});
    }
  }
  return m;
}

// An 8-bit RGB atlas with gradients and a checker, so a flip or a shift shows.
cv::Mat atlasTexture(int w, int h) {
  cv::Mat t(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      t.at<cv::Vec3b>(y, x) = {uchar(255 * x / std::max(1, w - 1)), uchar(255 * y / std::max(1, h - 1)),
                               uchar(((x / 4 + y / 4) % 2) ? 220 : 30)};
  return t;
}

// Kernel vs twin: every channel within 1e-5 except where the rasterizer's faces differ.
void compareRenders(const cv::Mat& k, const cv::Mat& t) {
  REQUIRE(k.size() == t.size());
  REQUIRE(k.type() == CV_32FC4);
  cv::Mat d;
  cv::absdiff(k.reshape(1), t.reshape(1), d);
  const int bad = cv::countNonZero(d > 1e-5f);
  CAPTURE(bad);
  CHECK(bad <= int(0.001 * double(d.total())));
}

// A mesh from a loaded glb: one part per primitive, TEXCOORD_0 flipped back to v up.
io::Mesh meshFromGlb(const tinygltf::Model& m) {
  auto bytes = [&](int accessor) {
    const auto& acc = m.accessors[size_t(accessor)];
    const auto& view = m.bufferViews[size_t(acc.bufferView)];
    return m.buffers[size_t(view.buffer)].data.data() + view.byteOffset + acc.byteOffset;
  };
  io::MeshData d;
  for (const auto& prim : m.meshes.at(0).primitives) {
    const int part = int(d.part_names.size());
    std::string name = std::to_string(part);
    name.insert(name.begin(), 'p');
    d.part_names.push_back(name);
    const int base = int(d.positions.size());
    const int pa = prim.attributes.at("POSITION"), ta = prim.attributes.at("TEXCOORD_0");
    const size_t n = m.accessors[size_t(pa)].count;
    const float* p = reinterpret_cast<const float*>(bytes(pa));
    const float* t = reinterpret_cast<const float*>(bytes(ta));
    for (size_t i = 0; i < n; ++i) {
      d.positions.push_back({p[3 * i], p[3 * i + 1], p[3 * i + 2]});
      d.uvs.push_back({t[2 * i], 1.0f - t[2 * i + 1]});
    }
    REQUIRE(m.accessors[size_t(prim.indices)].componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
    const size_t ni = m.accessors[size_t(prim.indices)].count;
    std::vector<uint32_t> idx(ni);
    std::memcpy(idx.data(), bytes(prim.indices), ni * 4);
    for (size_t i = 0; i + 2 < ni; i += 3) {
      std::vector<int> f{base + int(idx[i]), base + int(idx[i + 1]), base + int(idx[i + 2])};
      d.addFace(f, part, f);
    }
  }
  return io::buildMesh(d, {}, "glb");
}

// Fraction of covered pixels whose RGBA differs from `a` by more than 2/255.
double differingFraction(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a.reshape(1), b.reshape(1), d);
  return double(cv::countNonZero(d > 2.0f / 255.0f)) / double(d.total());
}

}  // namespace

TEST_CASE("Textured kernel matches its twin on odd sizes and every shading mode", "[kernel][geom]") {
  auto& ctx = testContext();
  const io::Mesh cube = atlasCube();
  const io::Mesh soup = triangleSoup(200, 11);
  const cv::Mat tex8 = atlasTexture(37, 23);
  cv::Mat tex4 = randomImage({19, 31}, 4, 3);
  for (const io::Mesh* mesh : {&cube, &soup}) {
    const auto corners = geom::flattenCorners(*mesh);
    const auto dmesh = geom::DeviceMesh::upload(ctx, corners);
    int view = 0;
    for (cv::Size s : oddSizes(true))
      for (int mode = 0; mode < 4; ++mode) {
        geom::ViewOptions vo;
        vo.width = s.width;
        vo.height = s.height;
        vo.orthographic = view % 2 == 1;
        const geom::Camera cam = geom::viewCamera(*mesh, (view * 11) % 60, vo);
        ++view;
        geom::TexturedOptions o;
        o.shading = mode == 0 ? geom::TexturedShading::none
                    : mode == 3 ? geom::TexturedShading::image
                                : geom::TexturedShading::light;
        if (mode == 2) o.light_direction = {0.3f, 0.8f, -0.5f};
        if (mode == 3) o.shading_image = randomImage(s, 1, 7);
        o.background = {0.1f, 0.2f, 0.3f, 0.0f};
        CAPTURE(mesh->faceCount(), s.width, s.height, mode, vo.orthographic, ctx.info().name);
        const cv::Mat& tex = mode % 2 ? tex4 : tex8;
        compareRenders(geom::renderTextured(ctx, dmesh, cam, tex, o), geom::ref::renderTextured(corners, cam, tex, o));
      }
  }
}

TEST_CASE("A textured plane filling an orthographic view shows the texture texel for texel", "[kernel][geom]") {
  auto& ctx = testContext();
  const int W = 37, H = 23;
  io::MeshData d;
  d.positions = {{0, 0, 0}, {float(W), 0, 0}, {float(W), float(H), 0}, {0, float(H), 0}};
  d.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  d.addFace({0, 1, 2, 3}, 0, {0, 1, 2, 3});
  const io::Mesh plane = io::buildMesh(d, {}, "plane");
  geom::Camera cam = geom::lookAt({W / 2.0, H / 2.0, 5}, {W / 2.0, H / 2.0, 0}, {0, 1, 0});
  cam.width = W;
  cam.height = H;
  cam.orthographic = true;
  cam.K = cv::Matx33d(1, 0, W / 2.0, 0, 1, H / 2.0, 0, 0, 1);
  const cv::Mat tex = randomImage({W, H}, 3, 21);
  geom::TexturedOptions o;
  o.shading = geom::TexturedShading::none;
  for (int which = 0; which < 2; ++which) {
    CAPTURE(which);
    const cv::Mat img = which == 0 ? geom::renderTextured(ctx, plane, cam, tex, o) : geom::ref::renderTextured(plane, cam, tex, o);
    std::vector<cv::Mat> ch;
    cv::split(img, ch);
    CHECK(cv::countNonZero(ch[3] != 1.0f) == 0);  // covered everywhere, opaque
    cv::Mat rgb;
    cv::merge(std::vector<cv::Mat>{ch[0], ch[1], ch[2]}, rgb);
    CHECK(maxAbsDiff(rgb, tex) < 1e-4);
  }
  // Headlight straight on: factor 1; a light along the plane: the ambient factor.
  o.shading = geom::TexturedShading::light;
  const cv::Mat lit = geom::renderTextured(ctx, plane, cam, tex, o);
  o.light_direction = {1, 0, 0};
  const cv::Mat side = geom::renderTextured(ctx, plane, cam, tex, o);
  std::vector<cv::Mat> a, b;
  cv::split(lit, a);
  cv::split(side, b);
  cv::Mat r0;
  cv::extractChannel(tex, r0, 0);
  CHECK(maxAbsDiff(a[0], r0) < 1e-4);
  CHECK(maxAbsDiff(b[0], r0 * 0.25) < 1e-4);
}

TEST_CASE("Exported OBJ+MTL+PNG and GLB re-import and render like the original atlas", "[kernel][geom][export]") {
  auto& ctx = testContext();
  const io::Mesh cube = atlasCube();
  const cv::Mat atlas = atlasTexture(96, 64);
  std::vector<io::Material> mats = io::defaultMaterials(cube);
  for (auto& m : mats) m.texture = atlas;  // one atlas shared by every part
  const fs::path dir = freshTempDir("textured_export");
  io::exportObj(dir / "cube.obj", cube, mats);
  io::exportGlb(dir / "cube.glb", cube, mats);

  geom::ViewOptions vo;
  vo.width = 160;
  vo.height = 120;
  geom::TexturedOptions o;
  for (int view : {0, 17, 42}) {
    CAPTURE(view);
    const geom::Camera cam = geom::viewCamera(cube, view, vo);
    const cv::Mat ref = geom::renderTextured(ctx, cube, cam, atlas, o);
    REQUIRE(cv::countNonZero(ref.reshape(1) > 0) > 1000);

    // OBJ: every part's PNG is the atlas, the mesh comes back with its UVs.
    const io::Mesh back = io::readMesh(dir / "cube.obj");
    REQUIRE(back.has_uvs);
    CHECK(back.faceCount() == cube.faceCount());
    for (const auto& name : io::detail::exportMaterialNames(cube, mats)) {
      const fs::path png = dir / ("cube_" + name + ".png");
      REQUIRE(fs::exists(png));
      CHECK(maxAbsDiff(io::readImage(png), cl::toFloatMat(atlas)) == 0.0);
    }
    const auto names = io::detail::exportMaterialNames(cube, mats);
    const cv::Mat obj = geom::renderTextured(ctx, back, cam, io::readImage(dir / ("cube_" + names[0] + ".png")), o);
    CHECK(differingFraction(obj, ref) < 0.002);

    // GLB: positions, TEXCOORD_0 (v flipped) and the embedded PNG.
    tinygltf::Model model;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    REQUIRE(loader.LoadBinaryFromFile(&model, &err, &warn, (dir / "cube.glb").string()));
    REQUIRE(!model.images.empty());
    const auto& img = model.images[0];
    cv::Mat decoded(img.height, img.width, CV_8UC(img.component), const_cast<unsigned char*>(img.image.data()));
    cv::Mat rgb;
    if (img.component == 4)
      cv::cvtColor(decoded, rgb, cv::COLOR_RGBA2RGB);
    else
      rgb = decoded.clone();
    CHECK(maxAbsDiff(cl::toFloatMat(rgb), cl::toFloatMat(atlas)) == 0.0);
    const cv::Mat glb = geom::renderTextured(ctx, meshFromGlb(model), cam, rgb, o);
    CHECK(differingFraction(glb, ref) < 0.002);
  }
}

TEST_CASE("Textured rendering rejects a mesh without UVs and bad options, turntables circle the mesh", "[geom]") {
  io::MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  d.addFace({0, 1, 2});
  const io::Mesh bare = io::buildMesh(d, {}, "bare");
  const geom::Camera cam = geom::viewCamera(bare, 0, {});
  CHECK_THROWS_AS(geom::ref::renderTextured(bare, cam, atlasTexture(4, 4)), InvalidInput);
  geom::TexturedOptions o;
  o.ambient = 2;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o = {};
  o.shading = geom::TexturedShading::image;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  CHECK_THROWS_AS(geom::textureRgba(cv::Mat(3, 3, CV_8UC2)), InvalidInput);

  const io::Mesh cube = atlasCube();
  const auto cams = geom::turntableCameras(cube, 8, 30.0);
  REQUIRE(cams.size() == 8);
  const auto s = geom::boundingSphere(cube);
  for (size_t i = 0; i < cams.size(); ++i) {
    const cv::Vec3d off = cams[i].center() - s.center;
    CHECK(std::asin(off[1] / cv::norm(off)) * 180 / CV_PI == Approx(30).margin(1e-6));  // elevation above +y
    const cv::Vec3d c = cams[i].project(s.center);
    CHECK(c[0] == Approx(256).margin(1e-6));  // looking at the centre
    CHECK(c[1] == Approx(256).margin(1e-6));
    if (i > 0) CHECK(cv::norm(cams[i].center() - cams[i - 1].center()) > 0.1);
  }
  CHECK_THROWS_AS(geom::turntableCameras(cube, 0), InvalidArgument);
}

TEST_CASE("A textured shape exports as shape.obj + shape.glb, with its novel and reframed cameras", "[geom][export]") {
  const io::Mesh cube = atlasCube();
  const fs::path dir = freshTempDir("textured_shape");
  geom::exportTexturedShape(dir, cube, atlasTexture(32, 16), {0, 0, 1});
  CHECK(fs::exists(dir / "shape.mtl"));
  CHECK(fs::exists(dir / "shape.glb"));
  REQUIRE(fs::exists(dir / "shape.obj"));
  CHECK(io::readMesh(dir / "shape.obj").faceCount() == cube.faceCount());

  // The novel view is turntable frame 3 of 8 at 20 degrees around `up`.
  geom::ViewOptions vo;
  vo.width = 160;
  vo.height = 120;
  vo.up = {0, 0, 1};
  const geom::Camera novel = geom::novelViewCamera(cube, 160, 120, {0, 0, 1});
  const geom::Camera frame3 = geom::turntableCameras(cube, 8, 20.0, vo)[3];
  CHECK(cv::norm(novel.R - frame3.R) == 0.0);
  CHECK(cv::norm(novel.t - frame3.t) == 0.0);
  CHECK(novel.width == 160);
  CHECK(novel.height == 120);

  // Reframed onto the cube scaled by 2 and moved: the same orientation and intrinsics, the
  // centre where the reference saw it, the eye twice as far.
  io::Mesh big = atlasCube();
  for (auto v : big.tri.vertices()) big.tri.set_point(v, big.tri.point(v) * 2.0f + OpenMesh::Vec3f(1, 2, 3));
  const geom::Camera ref = geom::viewCamera(cube, 17, vo);
  const geom::Camera re = geom::reframedCamera(ref, cube, big);
  const geom::BoundingSphere a = geom::boundingSphere(cube), b = geom::boundingSphere(big);
  CHECK(cv::norm(re.R - ref.R) == 0.0);
  CHECK(cv::norm(re.K - ref.K) == 0.0);
  const cv::Vec3d pa = ref.project(a.center), pb = re.project(b.center);
  CHECK(pb[0] == Approx(pa[0]).margin(1e-6));
  CHECK(pb[1] == Approx(pa[1]).margin(1e-6));
  CHECK(cv::norm(re.center() - b.center) == Approx(2 * cv::norm(ref.center() - a.center)).epsilon(1e-6));
}

}  // namespace retex::test
