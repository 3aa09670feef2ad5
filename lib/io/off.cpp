// OFF reader / writer ([ST][C][N]OFF, ascii). Line-oriented: one vertex or face
// per line, so optional colours can be told apart from texture coordinates.
#include <cmath>
#include <iterator>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "core/error.h"
#include "io/io_util.h"
#include "io/mesh_io.h"

namespace retex::io {

namespace {

// Yields the non-empty, comment-stripped lines of a text with their numbers.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  bool next(std::vector<std::string_view>& tokens, size_t& line_no) {
    while (pos_ < text_.size()) {
      size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      std::string_view line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      const size_t hash = line.find('#');
      if (hash != std::string_view::npos) line = line.substr(0, hash);
      detail::splitWhitespace(line, tokens);
      if (!tokens.empty()) {
        line_no = line_;
        return true;
      }
    }
    return false;
  }

 private:
  std::string_view text_;
  size_t pos_ = 0, line_ = 0;
};

}  // namespace

MeshData parseOff(std::string_view text, const fs::path& path) {
  const std::string subject = path.string();
  RETEX_CHECK_INPUT(!detail::looksBinary(text), subject, "binary OFF files are not supported");
  LineReader lines(text);
  std::vector<std::string_view> tok;
  size_t line_no = 0;
  RETEX_CHECK_INPUT(lines.next(tok, line_no), subject, "not an OFF file (no header)");

  std::string_view key = tok[0];
  bool st = false, colour = false, normal = false;
  auto prefix = [&key](std::string_view p) {
    if (key.substr(0, p.size()) != p) return false;
    key.remove_prefix(p.size());
    return true;
  };
  st = prefix("ST");
  colour = prefix("C");
  normal = prefix("N");
  if (key.substr(0, 1) == "4" || key.substr(0, 1) == "n") {
    throw InvalidInput("4D / n-dimensional OFF files are not supported", detail::lineSubject(path, line_no));
  }
  RETEX_CHECK_INPUT(key == "OFF", detail::lineSubject(path, line_no), "not an OFF file (header '{}')", sanitized(tok[0]));
  (void)colour;  // colours are skipped by position
  if (tok.size() > 1 && tok[1] == "BINARY") throw InvalidInput("binary OFF files are not supported", subject);

  std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
  if (counts.empty()) {
    RETEX_CHECK_INPUT(lines.next(tok, line_no), subject, "truncated OFF file (no vertex/face counts)");
    counts = tok;
  }
  size_t nv = 0, nf = 0;
  RETEX_CHECK_INPUT(counts.size() >= 2 && detail::parseInt(counts[0], nv) && detail::parseInt(counts[1], nf),
                    detail::lineSubject(path, line_no), "bad OFF counts line (expected: vertices faces edges)");
  RETEX_CHECK_INPUT(nv <= text.size() && nf <= text.size(), subject,
                    "truncated OFF file: declares {} vertices and {} faces", nv, nf);

  MeshData data;
  data.positions.reserve(nv);
  auto number = [&](std::string_view t, const char* what) {
    float v = 0;
    const std::string where = detail::lineSubject(path, line_no);
    RETEX_CHECK_INPUT(detail::parseFloat(t, v), where, "invalid number '{}' in {}", sanitized(t), what);
    RETEX_CHECK_INPUT(std::isfinite(v), where, "non-finite value '{}' in {}", sanitized(t), what);
    return v;
  };
  for (size_t i = 0; i < nv; ++i) {
    RETEX_CHECK_INPUT(lines.next(tok, line_no), subject, "truncated OFF file: expected {} vertices, found {}", nv, i);
    const size_t need = 3 + (normal ? 3 : 0) + (st ? 2 : 0);
    RETEX_CHECK_INPUT(tok.size() >= need, detail::lineSubject(path, line_no), "OFF vertex needs {} values, got {}",
                      need, tok.size());
    data.positions.emplace_back(number(tok[0], "vertex"), number(tok[1], "vertex"), number(tok[2], "vertex"));
    if (normal) data.normals.emplace_back(number(tok[3], "normal"), number(tok[4], "normal"), number(tok[5], "normal"));
    if (st) {
      data.uvs.emplace_back(number(tok[tok.size() - 2], "texture coordinate"),
                            number(tok[tok.size() - 1], "texture coordinate"));
    }
  }
  std::vector<int> corners;
  for (size_t f = 0; f < nf; ++f) {
    RETEX_CHECK_INPUT(lines.next(tok, line_no), subject, "truncated OFF file: expected {} faces, found {}", nf, f);
    const std::string where = detail::lineSubject(path, line_no);
    size_t n = 0;
    RETEX_CHECK_INPUT(detail::parseInt(tok[0], n), where, "invalid OFF face vertex count '{}'", sanitized(tok[0]));
    RETEX_CHECK_INPUT(n >= 3, where, "OFF face has {} vertices (need at least 3)", n);
    RETEX_CHECK_INPUT(n < tok.size(), where, "OFF face lists {} of {} vertex indices", tok.size() - 1, n);
    corners.clear();
    for (size_t k = 1; k <= n; ++k) {
      long long idx = -1;
      RETEX_CHECK_INPUT(detail::parseInt(tok[k], idx), where, "invalid vertex index '{}'", sanitized(tok[k]));
      RETEX_CHECK_INPUT(idx >= 0 && static_cast<size_t>(idx) < nv, where,
                        "face references vertex {} but there are {} vertices", idx, nv);
      corners.push_back(static_cast<int>(idx));
    }
    data.addFace(corners, 0, st ? corners : std::vector<int>{}, normal ? corners : std::vector<int>{});
  }
  return data;
}

std::string formatOff(const Mesh& mesh) {
  const TriMesh& tri = mesh.tri;
  std::string out = fmt::format("OFF\n{} {} 0\n", tri.n_vertices(), tri.n_faces());
  auto it = std::back_inserter(out);
  for (auto v : tri.vertices()) {
    const auto& p = tri.point(v);
    fmt::format_to(it, "{} {} {}\n", p[0], p[1], p[2]);
  }
  for (auto f : tri.faces()) {
    out += '3';
    for (auto h : tri.fh_range(f)) fmt::format_to(it, " {}", tri.to_vertex_handle(h).idx());
    out += '\n';
  }
  return out;
}

}  // namespace retex::io
