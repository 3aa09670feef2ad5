// glTF 2.0 binary (.glb) export through tinygltf (linked as a shared library;
// TINYGLTF_IMPLEMENTATION is not defined here).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>
#include <unordered_map>

#include <tiny_gltf.h>

#include "core/error.h"
#include "core/fs.h"
#include "io/export.h"
#include "io/image.h"

namespace retex::io {

namespace {

// A glTF vertex: one mesh vertex with one UV.
struct CornerKey {
  int vertex;
  std::uint32_t u_bits, v_bits, nx_bits, ny_bits, nz_bits;
  bool operator==(const CornerKey&) const = default;
};
struct CornerKeyHash {
  size_t operator()(const CornerKey& k) const {
    std::uint64_t h = static_cast<std::uint32_t>(k.vertex);
    for (std::uint32_t b : {k.u_bits, k.v_bits, k.nx_bits, k.ny_bits, k.nz_bits}) h = h * 0x9E3779B97F4A7C15ull ^ b;
    return static_cast<size_t>(h ^ (h >> 29));
  }
};

std::uint32_t bitsOf(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  return b;
}

// Appends typed data to the single buffer and views/accessors onto it.
class GlbBuilder {
 public:
  explicit GlbBuilder(tinygltf::Model& model) : model_(model) {
    model_.buffers.resize(1);
  }

  int addView(const void* data, size_t bytes, int target) {
    auto& buf = model_.buffers[0].data;
    while (buf.size() % 4) buf.push_back(0);  // every view starts 4-byte aligned
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buf.size();
    view.byteLength = bytes;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + bytes);
    model_.bufferViews.push_back(view);
    return static_cast<int>(model_.bufferViews.size()) - 1;
  }

  int addAccessor(const std::vector<float>& values, int type, int components, bool with_bounds) {
    const int view = addView(values.data(), values.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
    tinygltf::Accessor acc;
    acc.bufferView = view;
    acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    acc.count = values.size() / static_cast<size_t>(components);
    acc.type = type;
    if (with_bounds) {
      acc.minValues.assign(static_cast<size_t>(components), std::numeric_limits<double>::infinity());
      acc.maxValues.assign(static_cast<size_t>(components), -std::numeric_limits<double>::infinity());
      for (size_t i = 0; i < values.size(); ++i) {
        const size_t c = i % static_cast<size_t>(components);
        acc.minValues[c] = std::min(acc.minValues[c], static_cast<double>(values[i]));
        acc.maxValues[c] = std::max(acc.maxValues[c], static_cast<double>(values[i]));
      }
    }
    model_.accessors.push_back(acc);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

  int addIndices(const std::vector<std::uint32_t>& indices) {
    const int view = addView(indices.data(), indices.size() * sizeof(std::uint32_t),
                             TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    tinygltf::Accessor acc;
    acc.bufferView = view;
    acc.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    acc.count = indices.size();
    acc.type = TINYGLTF_TYPE_SCALAR;
    model_.accessors.push_back(acc);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

  int addPngImage(const std::string& png, const std::string& name) {
    tinygltf::Image image;
    image.name = name;
    image.mimeType = "image/png";
    image.bufferView = addView(png.data(), png.size(), 0);  // image views have no target
    model_.images.push_back(image);
    return static_cast<int>(model_.images.size()) - 1;
  }

 private:
  tinygltf::Model& model_;
};

OpenMesh::Vec3f unitNormal(const TriMesh& tri, TriMesh::HalfedgeHandle h, TriMesh::FaceHandle f) {
  OpenMesh::Vec3f n = tri.normal(h);  // the corner's normal (io/mesh.h)
  float len = n.norm();
  if (!(len > 1e-12f) || !std::isfinite(len)) {
    n = tri.normal(f);
    len = n.norm();
  }
  if (!(len > 1e-12f) || !std::isfinite(len)) return OpenMesh::Vec3f(0, 0, 1);
  return n / len;
}

bool hasTranslucentAlpha(const cv::Mat& texture) {
  if (texture.empty() || texture.channels() != 4) return false;
  cv::Mat alpha;
  cv::extractChannel(texture, alpha, 3);
  double lo = 0, hi = 0;
  cv::minMaxLoc(alpha, &lo, &hi);
  const double opaque = texture.depth() == CV_8U ? 255.0 : texture.depth() == CV_16U ? 65535.0 : 1.0;
  return lo < opaque;
}

}  // namespace

void exportGlb(const fs::path& glb_path, const Mesh& mesh, const std::vector<Material>& materials,
               const ExportOptions& options) {
  options.check();
  detail::checkExportInputs(mesh, materials, glb_path);
  const std::vector<std::string> names = detail::exportMaterialNames(mesh, materials);
  const TriMesh& tri = mesh.tri;

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = std::string("retex ") + RETEX_VERSION;
  GlbBuilder builder(model);

  // Materials (one per part, index == part id) and their embedded textures.
  int sampler = -1;
  for (size_t i = 0; i < materials.size(); ++i) {
    const Material& m = materials[i];
    tinygltf::Material gm;
    gm.name = names[i];
    const cv::Vec4f& c = m.base_color;
    gm.pbrMetallicRoughness.baseColorFactor = {c[0], c[1], c[2], c[3]};
    gm.pbrMetallicRoughness.metallicFactor = 0.0;
    gm.pbrMetallicRoughness.roughnessFactor = 1.0;
    gm.doubleSided = options.double_sided;
    if (c[3] < 1.0f || hasTranslucentAlpha(m.texture)) gm.alphaMode = "BLEND";
    if (!m.texture.empty()) {
      const std::string png = detail::texturePng(m.texture, options.png_compression, glb_path);
      if (sampler < 0) {
        tinygltf::Sampler s;
        s.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
        s.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
        s.wrapS = TINYGLTF_TEXTURE_WRAP_REPEAT;
        s.wrapT = TINYGLTF_TEXTURE_WRAP_REPEAT;
        model.samplers.push_back(s);
        sampler = 0;
      }
      tinygltf::Texture texture;
      texture.name = names[i];
      texture.sampler = sampler;
      texture.source = builder.addPngImage(png, names[i]);
      model.textures.push_back(texture);
      gm.pbrMetallicRoughness.baseColorTexture.index = static_cast<int>(model.textures.size()) - 1;
    }
    model.materials.push_back(gm);
  }

  // One primitive per non-empty part.
  std::vector<std::vector<TriMesh::FaceHandle>> by_part(materials.size());
  for (auto f : tri.faces()) by_part[static_cast<size_t>(mesh.partOf(f))].push_back(f);

  tinygltf::Mesh gmesh;
  gmesh.name = "mesh";
  const bool uvs = mesh.has_uvs;
  const cv::Matx33d to_y_up = rotationToYUp(options.up);
  for (size_t p = 0; p < by_part.size(); ++p) {
    if (by_part[p].empty()) continue;
    std::unordered_map<CornerKey, std::uint32_t, CornerKeyHash> index_of;
    std::vector<float> positions, normals, texcoords;
    std::vector<std::uint32_t> indices;
    indices.reserve(by_part[p].size() * 3);
    for (auto f : by_part[p]) {
      for (auto h : tri.fh_range(f)) {
        const auto v = tri.to_vertex_handle(h);
        const auto& t = tri.texcoord2D(h);
        const auto n = unitNormal(tri, h, f);
        const CornerKey key{v.idx(),
                            uvs ? bitsOf(t[0]) : 0u,
                            uvs ? bitsOf(t[1]) : 0u,
                            options.write_normals ? bitsOf(n[0]) : 0u,
                            options.write_normals ? bitsOf(n[1]) : 0u,
                            options.write_normals ? bitsOf(n[2]) : 0u};
        auto [it, inserted] = index_of.emplace(key, static_cast<std::uint32_t>(index_of.size()));
        if (inserted) {
          const auto& pt = tri.point(v);
          const cv::Vec3d q = to_y_up * cv::Vec3d(pt[0], pt[1], pt[2]);
          positions.insert(positions.end(), {float(q[0]), float(q[1]), float(q[2])});
          const cv::Vec3d m = to_y_up * cv::Vec3d(n[0], n[1], n[2]);
          normals.insert(normals.end(), {float(m[0]), float(m[1]), float(m[2])});
          if (uvs) texcoords.insert(texcoords.end(), {t[0], 1.0f - t[1]});  // glTF UV origin is top-left
        }
        indices.push_back(it->second);
      }
    }
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.material = static_cast<int>(p);
    prim.attributes["POSITION"] = builder.addAccessor(positions, TINYGLTF_TYPE_VEC3, 3, true);
    if (options.write_normals) prim.attributes["NORMAL"] = builder.addAccessor(normals, TINYGLTF_TYPE_VEC3, 3, false);
    if (uvs) prim.attributes["TEXCOORD_0"] = builder.addAccessor(texcoords, TINYGLTF_TYPE_VEC2, 2, false);
    prim.indices = builder.addIndices(indices);
    gmesh.primitives.push_back(prim);
  }
  model.meshes.push_back(gmesh);

  tinygltf::Node node;
  node.mesh = 0;
  node.name = glb_path.stem().string();
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes = {0};
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  auto& buf = model.buffers[0].data;
  while (buf.size() % 4) buf.push_back(0);

  std::ostringstream stream;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, stream, false, true) || !stream) {
    throw Error("glTF serialisation failed", glb_path.string());
  }
  writeFileAtomic(glb_path, stream.str());
}

}  // namespace retex::io
