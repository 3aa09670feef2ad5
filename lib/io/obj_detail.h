#pragma once
// Internal: the OBJ text writer shared by writeMesh and exportObj.
#include <string>
#include <vector>

#include "io/mesh.h"

namespace retex::io::detail {

struct ObjTextOptions {
  bool write_uvs = true;                    // vt lines and v/vt corners when the mesh has UVs
  bool write_normals = true;                // vn lines when the mesh has normals
  std::string mtllib;                       // `mtllib` file name, "" = none
  std::vector<std::string> part_materials;  // `usemtl` per part ("" or absent = none)
};

// OBJ text: v, vn (one per vertex), vt (deduplicated corner UVs), then one
// `g <part name>` block per non-empty part with its faces.
std::string formatObjText(const Mesh& mesh, const ObjTextOptions& options);

// A part name made safe for a one-line OBJ statement (no '#', no line breaks).
std::string objSafeName(const std::string& name, int part_id);

}  // namespace retex::io::detail
