// The project's Wavefront OBJ parser (see mesh_io.h for what it accepts).
// Unlike OpenMesh's reader it keeps g/o groups as parts and rejects any number
// it cannot parse instead of skipping the line (which would shift every later index).
#include <cmath>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/error.h"
#include "io/io_util.h"
#include "io/mesh_io.h"

namespace retex::io {

namespace {

using detail::lineSubject;

class ObjParser {
 public:
  ObjParser(const fs::path& subject) : subject_(subject) {}

  MeshData parse(std::string_view text) {
    RETEX_CHECK_INPUT(!detail::looksBinary(text), subject_.string(),
                      "not a text OBJ file (contains binary data)");
    size_t pos = 0, line_no = 0;
    std::string joined;
    while (pos < text.size()) {
      const size_t first_line = line_no + 1;
      std::string_view line = nextLine(text, pos, line_no);
      if (endsWithContinuation(line)) {
        joined.assign(stripContinuation(line));
        while (pos < text.size()) {
          std::string_view more = nextLine(text, pos, line_no);
          const bool again = endsWithContinuation(more);
          joined += ' ';
          joined += again ? stripContinuation(more) : more;
          if (!again) break;
        }
        statement(joined, first_line);
      } else {
        statement(line, first_line);
      }
    }
    checkIndices();
    data_.part_names = part_names_;
    data_.part_materials = part_materials_;
    return std::move(data_);
  }

 private:
  static std::string_view nextLine(std::string_view text, size_t& pos, size_t& line_no) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return line;
  }
  static bool endsWithContinuation(std::string_view line) {
    line = detail::trim(line);
    return !line.empty() && line.back() == '\\';
  }
  static std::string_view stripContinuation(std::string_view line) {
    line = detail::trim(line);
    line.remove_suffix(1);
    return line;
  }

  // Names become part names, glTF / JSON strings and file names: they must be UTF-8.
  void requireUtf8(size_t line, std::string_view name, const char* what) const {
    if (!validUtf8(name)) fail(line, fmt::format("{} '{}' is not valid UTF-8", what, sanitized(name)));
  }

  [[noreturn]] void fail(size_t line, const std::string& message) const {
    throw InvalidInput(message, lineSubject(subject_, line));
  }

  void statement(std::string_view line, size_t line_no) {
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    detail::splitWhitespace(line, tokens_);
    if (tokens_.empty()) return;
    const std::string_view key = tokens_[0];
    if (key == "v") {
      vertex(line_no);
    } else if (key == "vt") {
      texcoord(line_no);
    } else if (key == "vn") {
      normal(line_no);
    } else if (key == "f" || key == "fo") {
      face(line_no);
    } else if (key == "g") {
      std::string name;
      for (size_t i = 1; i < tokens_.size(); ++i) {
        if (i > 1) name += ' ';
        name += tokens_[i];
      }
      requireUtf8(line_no, name, "group name");
      group_ = name.empty() ? std::string("default") : name;
      current_part_ = -1;
    } else if (key == "o") {
      object_ = restOfLine(line);
      requireUtf8(line_no, *object_, "object name");
      group_.reset();  // a new object: its groups (if any) follow
      if (object_->empty()) object_.reset();
      current_part_ = -1;
    } else if (key == "usemtl") {
      material_ = restOfLine(line);
      requireUtf8(line_no, material_, "material name");
      if (current_part_ >= 0 && part_materials_[static_cast<size_t>(current_part_)].empty()) {
        part_materials_[static_cast<size_t>(current_part_)] = material_;
      }
    }
    // Everything else (mtllib, s, l, p, vp, curves, ...) carries no triangle data.
  }

  std::string restOfLine(std::string_view line) const {
    line = detail::trim(line);
    line.remove_prefix(tokens_[0].size());
    return std::string(detail::trim(line));
  }

  float number(size_t i, size_t line_no) const {
    float value = 0;
    const std::string_view tok = tokens_[i];
    if (!detail::parseFloat(tok, value)) {
      fail(line_no, fmt::format("invalid number '{}' in '{}' statement", sanitized(tok), sanitized(tokens_[0])));
    }
    if (!std::isfinite(value)) {
      fail(line_no, fmt::format("non-finite value '{}' in '{}' statement", sanitized(tok), sanitized(tokens_[0])));
    }
    return value;
  }

  void vertex(size_t line_no) {
    const size_t n = tokens_.size() - 1;
    if (n < 3) fail(line_no, fmt::format("vertex needs 3 coordinates, got {}", n));
    if (n > 7) fail(line_no, fmt::format("vertex has {} values (at most 7: x y z [w] or x y z r g b [a])", n));
    OpenMesh::Vec3f p(number(1, line_no), number(2, line_no), number(3, line_no));
    for (size_t i = 4; i <= n; ++i) number(i, line_no);  // w or colour: validated, ignored
    data_.positions.push_back(p);
  }

  void texcoord(size_t line_no) {
    const size_t n = tokens_.size() - 1;
    if (n < 1 || n > 3) fail(line_no, fmt::format("texture coordinate needs 1 to 3 values, got {}", n));
    const float u = number(1, line_no);
    const float v = n >= 2 ? number(2, line_no) : 0.0f;
    if (n == 3) number(3, line_no);
    data_.uvs.emplace_back(u, v);
  }

  void normal(size_t line_no) {
    const size_t n = tokens_.size() - 1;
    if (n != 3) fail(line_no, fmt::format("normal needs 3 values, got {}", n));
    data_.normals.emplace_back(number(1, line_no), number(2, line_no), number(3, line_no));
  }

  // Resolves a 1-based or negative (relative) OBJ index to 0-based; positive
  // indices are range-checked after parsing (forward references are tolerated).
  int index(std::string_view tok, size_t defined, const char* what, size_t line_no) const {
    long long i = 0;
    if (!detail::parseInt(tok, i)) fail(line_no, fmt::format("invalid {} index '{}'", what, sanitized(tok)));
    if (i == 0) fail(line_no, fmt::format("{} index 0 is invalid (OBJ indices start at 1)", what));
    if (i < 0) {
      if (0ULL - static_cast<unsigned long long>(i) > defined) {  // |i|, also for LLONG_MIN
        fail(line_no, fmt::format("relative {} index {} reaches before the first {} ({} defined so far)", what,
                                  i, what, defined));
      }
      return static_cast<int>(static_cast<long long>(defined) + i);
    }
    if (i > std::numeric_limits<int>::max()) fail(line_no, fmt::format("{} index {} is too large", what, i));
    return static_cast<int>(i - 1);
  }

  void face(size_t line_no) {
    const size_t n = tokens_.size() - 1;
    if (n < 3) fail(line_no, fmt::format("face needs at least 3 vertices, got {}", n));
    corners_v_.clear();
    corners_t_.clear();
    corners_n_.clear();
    bool any_t = false, any_n = false;
    for (size_t k = 1; k <= n; ++k) {
      const std::string_view tok = tokens_[k];
      const size_t s1 = tok.find('/');
      std::string_view vs = tok.substr(0, s1), ts, ns;
      if (s1 != std::string_view::npos) {
        const size_t s2 = tok.find('/', s1 + 1);
        ts = tok.substr(s1 + 1, s2 == std::string_view::npos ? std::string_view::npos : s2 - s1 - 1);
        if (s2 != std::string_view::npos) {
          ns = tok.substr(s2 + 1);
          if (ns.find('/') != std::string_view::npos || ns.empty()) {
            fail(line_no, fmt::format("invalid face corner '{}'", sanitized(tok)));
          }
        }
      }
      if (vs.empty()) fail(line_no, fmt::format("invalid face corner '{}' (no vertex index)", sanitized(tok)));
      corners_v_.push_back(index(vs, data_.positions.size(), "vertex", line_no));
      corners_t_.push_back(ts.empty() ? -1 : index(ts, data_.uvs.size(), "texture coordinate", line_no));
      corners_n_.push_back(ns.empty() ? -1 : index(ns, data_.normals.size(), "normal", line_no));
      any_t = any_t || !ts.empty();
      any_n = any_n || !ns.empty();
    }
    data_.addFace(corners_v_, partId(), any_t ? corners_t_ : std::vector<int>{},
                  any_n ? corners_n_ : std::vector<int>{});
    face_lines_.push_back(line_no);
  }

  int partId() {
    if (current_part_ >= 0) return current_part_;
    const std::string name = group_ ? *group_ : object_ ? *object_ : std::string("default");
    auto it = part_ids_.find(name);
    if (it == part_ids_.end()) {
      it = part_ids_.emplace(name, static_cast<int>(part_names_.size())).first;
      part_names_.push_back(name);
      part_materials_.push_back(material_);
    }
    current_part_ = it->second;
    if (part_materials_[static_cast<size_t>(current_part_)].empty()) {
      part_materials_[static_cast<size_t>(current_part_)] = material_;
    }
    return current_part_;
  }

  void checkIndices() const {
    const auto check = [&](const std::vector<int>& corners, size_t count, const char* what) {
      if (corners.empty()) return;
      for (size_t f = 0; f < data_.faceCount(); ++f) {
        for (size_t c = data_.face_start[f]; c < data_.face_start[f + 1]; ++c) {
          const int i = corners[c];
          if (i >= 0 && static_cast<size_t>(i) >= count) {
            fail(face_lines_[f], fmt::format("{} index {} out of range ({} in the file)", what, i + 1, count));
          }
        }
      }
    };
    check(data_.corner_vertex, data_.positions.size(), "vertex");
    check(data_.corner_uv, data_.uvs.size(), "texture coordinate");
    check(data_.corner_normal, data_.normals.size(), "normal");
  }

  const fs::path& subject_;
  MeshData data_;
  std::vector<std::string_view> tokens_;
  std::vector<int> corners_v_, corners_t_, corners_n_;
  std::vector<size_t> face_lines_;
  std::optional<std::string> group_, object_;
  std::string material_;
  int current_part_ = -1;
  std::vector<std::string> part_names_, part_materials_;
  std::unordered_map<std::string, int> part_ids_;
};

}  // namespace

MeshData parseObj(std::string_view text, const fs::path& subject) {
  ObjParser parser(subject);
  return parser.parse(text);
}

}  // namespace retex::io
