#pragma once
// Textured-mesh export: Wavefront OBJ + MTL + PNG textures, and glTF 2.0 binary (.glb).
//
// A textured mesh is a Mesh plus one Material per part (materials[i] belongs to
// part i, so materials.size() == mesh.partCount()). UVs are taken from the mesh's
// halfedge texcoords (OBJ convention, v up); textures are ordinary images (row 0
// at the top), so texel (u, v) is at pixel (u * width, (1 - v) * height).
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "io/mesh.h"

namespace retex::io {

namespace fs = std::filesystem;

// The look of one part.
struct Material {
  std::string name;                     // material name; "" = the part's name (made unique and whitespace-free on export)
  cv::Mat texture;                      // base colour texture, RGB(A) order, CV_32F in [0,1] or CV_8U; empty = none
  cv::Vec4f base_color{1, 1, 1, 1};     // RGBA factor (multiplies the texture; alone when there is none)
};

struct ExportOptions {
  bool double_sided = true;     // glTF materials render both faces (meshes from OBJ are often inconsistently oriented)
  bool write_normals = true;    // write vertex normals (OBJ vn, glTF NORMAL)
  int png_compression = 6;      // zlib level of the texture PNGs, 0..9
  // The mesh's up direction. glTF is +Y up (glTF 2.0 §3.4): exportGlb writes the mesh
  // turned by rotationToYUp(up), so a +Z-up chair stands in Blender or a web viewer. OBJ
  // stays in the mesh's own frame. (0, 1, 0) writes coordinates as they are.
  cv::Vec3d up{0, 1, 0};
  void check() const;           // throws InvalidArgument naming the field
};

// Writes `obj_path` (OBJ with mtllib, one `g <part>` + `usemtl` block per part,
// v/vt/vn), `<stem>.mtl` next to it (newmtl, Kd from base_color, d for alpha,
// map_Kd) and one PNG per textured part (`<stem>_<material>.png`). Textures and
// MTL are written before the OBJ; every file atomically.
// Throws InvalidArgument when materials.size() != mesh.partCount() or the mesh is empty.
void exportObj(const fs::path& obj_path, const Mesh& mesh, const std::vector<Material>& materials,
               const ExportOptions& options = {});

// Writes a glTF 2.0 binary file: one mesh with one TRIANGLES primitive per
// non-empty part, vertices split per unique corner, POSITION (with
// min/max), NORMAL (unit), TEXCOORD_0 (v_gltf = 1 - v_obj) when the mesh has UVs,
// uint32 indices; one PBR metallic-roughness material per part (metallic 0,
// roughness 1, baseColorFactor, baseColorTexture embedded as PNG in a
// bufferView); a scene with one node. Positions and normals are turned by
// rotationToYUp(options.up) (glTF is +Y up); NORMAL is the mesh's corner normals (a
// corner is split per unique (vertex, UV, normal)). Written atomically.
void exportGlb(const fs::path& glb_path, const Mesh& mesh, const std::vector<Material>& materials,
               const ExportOptions& options = {});

// The rotation (det +1) taking the unit vector along `up` to +Y by the smallest angle: for
// +Z up (x, y, z) -> (x, z, -y), exactly what Blender's glTF importer undoes; for -Y up a
// half turn about X. Throws InvalidArgument("up") for a zero or non-finite vector.
cv::Matx33d rotationToYUp(const cv::Vec3d& up);

// Materials named after the parts, untextured, white: a starting point for callers.
std::vector<Material> defaultMaterials(const Mesh& mesh);

namespace detail {
// Unique, whitespace-free material names (materials[i].name or the part name).
std::vector<std::string> exportMaterialNames(const Mesh& mesh, const std::vector<Material>& materials);
// Checks the mesh/material pairing; throws InvalidArgument.
void checkExportInputs(const Mesh& mesh, const std::vector<Material>& materials, const fs::path& path);
// A texture encoded as an 8-bit RGB(A) PNG (gray is expanded to 3 channels); `path` names
// it in errors.
std::string texturePng(const cv::Mat& texture, int compression, const fs::path& path);
}  // namespace detail

}  // namespace retex::io
