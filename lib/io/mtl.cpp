#include "io/mtl.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

#include "core/error.h"
#include "io/image.h"
#include "io/io_util.h"

namespace retex::io {

const MtlMaterial* MtlLibrary::find(std::string_view name) const {
  for (const MtlMaterial& m : materials)
    if (m.name == name) return &m;
  return nullptr;
}

namespace {

std::string rest(std::string_view line, std::string_view key) {
  line = detail::trim(line);
  line.remove_prefix(key.size());
  return std::string(detail::trim(line));
}

}  // namespace

MtlLibrary parseMtl(std::string_view text, const std::string& subject) {
  RETEX_CHECK_INPUT(!detail::looksBinary(text), subject, "not a text MTL file (NUL bytes)");
  MtlLibrary lib;
  std::set<std::string> dropped_seen;
  auto drop = [&](const std::string& what) {
    if (dropped_seen.insert(what).second) lib.dropped.push_back(what);
  };
  std::vector<std::string_view> tokens;
  size_t line_no = 0, pos = 0;
  while (pos <= text.size()) {
    const size_t end = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    detail::splitWhitespace(line, tokens);
    if (tokens.empty()) {
      if (end == text.size()) break;
      continue;
    }
    const std::string where = subject + ":" + std::to_string(line_no);
    const std::string key(tokens[0]);
    if (key == "newmtl") {
      const std::string name = rest(line, tokens[0]);
      RETEX_CHECK_INPUT(!name.empty(), where, "newmtl without a name");
      RETEX_CHECK_INPUT(validUtf8(name), where, "material name is not valid UTF-8: '{}'", sanitized(name));
      RETEX_CHECK_INPUT(!lib.find(name), where, "material '{}' is defined twice", sanitized(name));
      lib.materials.push_back({name, {1, 1, 1, 1}, {}});
    } else {
      RETEX_CHECK_INPUT(!lib.materials.empty(), where, "'{}' before any newmtl", sanitized(key));
      MtlMaterial& m = lib.materials.back();
      auto number = [&](std::string_view t, const char* what, bool clamp) {
        float v = 0;
        RETEX_CHECK_INPUT(detail::parseFloat(t, v) && std::isfinite(v) && v >= 0 && (clamp || v <= 1), where,
                          "{} must be a number in [0, 1], got '{}'", what, sanitized(t));
        return std::min(v, 1.0f);  // Kd above 1 (some exporters' HDR albedo) is clamped
      };
      if (key == "Kd") {
        RETEX_CHECK_INPUT(tokens.size() == 2 || tokens.size() == 4, where, "Kd needs 1 or 3 numbers");
        if (tokens[1] == "spectral" || tokens[1] == "xyz") throw InvalidInput("Kd spectral / xyz is not supported", where);
        for (int c = 0; c < 3; ++c) m.color[c] = number(tokens[tokens.size() == 2 ? 1 : size_t(c) + 1], "Kd", true);
      } else if (key == "d" || key == "Tr") {
        RETEX_CHECK_INPUT(tokens.size() >= 2, where, "{} needs a number", key);
        const std::string_view v = tokens.size() >= 3 && tokens[1] == "-halo" ? tokens[2] : tokens[1];
        const float x = number(v, key.c_str(), false);
        m.color[3] = key == "d" ? x : 1 - x;
      } else if (key == "map_Kd") {
        // Options (-s u v w, -o ..., -bm x, -clamp on, ...) come first; the file is the rest.
        size_t i = 1;
        while (i < tokens.size() && tokens[i].size() > 1 && tokens[i][0] == '-') {
          std::string what = "map_Kd ";  // (not "literal" + string: g++ 12 -Wrestrict false positive)
          what += tokens[i];
          drop(what);
          const std::string opt(tokens[i]);
          const size_t args = (opt == "-s" || opt == "-o" || opt == "-t") ? 3 : (opt == "-mm") ? 2 : 1;
          i += 1;
          for (size_t k = 0; k < args && i < tokens.size(); ++k) {
            float dummy;
            if (opt == "-s" || opt == "-o" || opt == "-t") {
              if (!detail::parseFloat(tokens[i], dummy)) break;  // v, w are optional
            }
            ++i;
          }
        }
        RETEX_CHECK_INPUT(i < tokens.size(), where, "map_Kd without a file name");
        const std::string_view all = detail::trim(line);
        const size_t at = size_t(tokens[i].data() - all.data());
        m.map_kd = std::string(detail::trim(all.substr(at)));
        RETEX_CHECK_INPUT(validUtf8(m.map_kd), where, "texture file name is not valid UTF-8");
      } else {
        drop(key);
      }
    }
    if (end == text.size()) break;
  }
  return lib;
}

std::vector<std::string> objMaterialLibraries(std::string_view obj_text) {
  std::vector<std::string> out;
  size_t pos = 0;
  while (pos < obj_text.size()) {
    const size_t end = std::min(obj_text.find('\n', pos), obj_text.size());
    std::string_view line = detail::trim(obj_text.substr(pos, end - pos));
    pos = end + 1;
    if (line.size() > 7 && line.substr(0, 6) == "mtllib" && std::isspace(static_cast<unsigned char>(line[6]))) {
      if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
      const std::string name(detail::trim(line.substr(6)));
      if (!name.empty() && validUtf8(name)) out.push_back(name);
    }
  }
  return out;
}

std::vector<Material> objMaterials(const fs::path& obj_path, const Mesh& mesh, std::vector<std::string>& notes) {
  std::vector<Material> materials = defaultMaterials(mesh);
  const std::string obj_text = detail::readInputFile(obj_path);
  const std::vector<std::string> libs = objMaterialLibraries(obj_text);
  bool any_usemtl = false;
  for (const std::string& m : mesh.part_materials) any_usemtl = any_usemtl || !m.empty();
  if (libs.empty()) {
    if (any_usemtl) notes.push_back("the OBJ names materials (usemtl) but no mtllib: parts stay white");
    return materials;
  }
  struct Loaded {
    MtlLibrary lib;
    fs::path dir;
  };
  std::vector<Loaded> loaded;
  for (const std::string& name : libs) {
    const fs::path path = obj_path.parent_path() / name;
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) {
      notes.push_back(fmt::format("material library '{}' not found: its materials are dropped", sanitized(name)));
      continue;
    }
    Loaded l{parseMtl(detail::readInputFile(path), path.string()), path.parent_path()};
    if (!l.lib.dropped.empty()) {
      std::string list;
      for (const std::string& d : l.lib.dropped) list += (list.empty() ? "" : ", ") + sanitized(d);
      notes.push_back(fmt::format("{}: not carried over ({}): only Kd, d and map_Kd are", sanitized(name), list));
    }
    loaded.push_back(std::move(l));
  }
  for (int p = 0; p < mesh.partCount(); ++p) {
    const std::string& want = mesh.part_materials[size_t(p)];
    if (want.empty()) continue;
    const MtlMaterial* found = nullptr;
    const fs::path* dir = nullptr;
    for (const Loaded& l : loaded)
      if ((found = l.lib.find(want))) {
        dir = &l.dir;
        break;
      }
    if (!found) {
      notes.push_back(fmt::format("material '{}' of part '{}' is in no material library: the part stays white",
                                  sanitized(want), sanitized(mesh.part_names[size_t(p)])));
      continue;
    }
    Material& m = materials[size_t(p)];
    m.name = found->name;
    m.base_color = found->color;
    // map_Kd multiplies Kd in the MTL spec, but exporters write a placeholder Kd (Blender:
    // 0.8) beside a texture; like obj2gltf, a textured material keeps only its opacity.
    if (!found->map_kd.empty()) m.base_color = {1, 1, 1, found->color[3]};
    if (!found->map_kd.empty()) {
      const fs::path tex = *dir / found->map_kd;
      std::error_code ec;
      if (!fs::is_regular_file(tex, ec)) {
        notes.push_back(fmt::format("texture '{}' of material '{}' not found: its Kd colour is kept",
                                    sanitized(found->map_kd), sanitized(found->name)));
        continue;
      }
      m.texture = readImage(tex);
    }
  }
  return materials;
}

}  // namespace retex::io
