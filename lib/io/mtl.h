#pragma once
// Wavefront MTL material libraries: what `retex convert` needs to carry a textured OBJ's
// look into glTF (issue 19, item 4). Read: newmtl, Kd (diffuse colour), d / Tr (opacity),
// map_Kd (diffuse texture; its options such as -s / -o / -bm are skipped with a note, the
// file name is the rest of the line). Every other statement (Ka, Ks, Ns, illum, map_Bump,
// PBR extensions, ...) is counted as dropped, so the caller can say what it leaves out.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "io/export.h"
#include "io/mesh.h"

namespace retex::io {

struct MtlMaterial {
  std::string name;                 // newmtl
  cv::Vec4f color{1, 1, 1, 1};      // Kd (RGB) and d (alpha; Tr = 1 - d)
  std::string map_kd;               // map_Kd file name as written ("" = none)
};

struct MtlLibrary {
  std::vector<MtlMaterial> materials;
  std::vector<std::string> dropped;  // statements not carried over, unique, in first-seen order ("Ks", "map_Bump", "map_Kd -s")
  const MtlMaterial* find(std::string_view name) const;
};

// Parses MTL text. `subject` (the file) names it in errors: InvalidInput for a binary
// file, a statement before any newmtl, a malformed number (Kd needs 3 finite numbers >= 0,
// or 1 to replicate, clamped to 1; d / Tr one in [0, 1]), a map_Kd without a file name, a name
// that is not UTF-8, or a repeated newmtl.
MtlLibrary parseMtl(std::string_view text, const std::string& subject);

// The `mtllib` file names of an OBJ text, in order (names with spaces kept whole).
std::vector<std::string> objMaterialLibraries(std::string_view obj_text);

// The export materials of an OBJ read from `obj_path` (one per part, by the part's
// `usemtl`), from its material libraries: Kd / d as base colour and map_Kd as texture,
// both resolved relative to the MTL file. What cannot be carried (a missing library or
// texture file, a usemtl with no newmtl, dropped statements) is appended to `notes` as
// one line each, and that part keeps the default white material. Corrupt MTL or texture
// files are InvalidInput naming them.
std::vector<Material> objMaterials(const fs::path& obj_path, const Mesh& mesh, std::vector<std::string>& notes);

}  // namespace retex::io
