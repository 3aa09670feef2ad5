// The project's PLY reader and writer (ascii, binary little / big endian).
// OpenMesh's reader does not expose integer face properties such as `part`
// reliably, so parts would be lost; this one keeps them (and their names, from
// `comment part <id> <name>` header lines).
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "core/error.h"
#include "io/io_util.h"
#include "io/mesh_io.h"

namespace retex::io {

namespace {

enum class PType { I8, U8, I16, U16, I32, U32, F32, F64 };

bool typeFromName(std::string_view name, PType& type) {
  static const std::pair<std::string_view, PType> kNames[] = {
      {"char", PType::I8},    {"int8", PType::I8},     {"uchar", PType::U8},   {"uint8", PType::U8},
      {"short", PType::I16},  {"int16", PType::I16},   {"ushort", PType::U16}, {"uint16", PType::U16},
      {"int", PType::I32},    {"int32", PType::I32},   {"uint", PType::U32},   {"uint32", PType::U32},
      {"float", PType::F32},  {"float32", PType::F32}, {"double", PType::F64}, {"float64", PType::F64}};
  for (const auto& [n, t] : kNames) {
    if (n == name) {
      type = t;
      return true;
    }
  }
  return false;
}

size_t typeSize(PType t) {
  switch (t) {
    case PType::I8:
    case PType::U8: return 1;
    case PType::I16:
    case PType::U16: return 2;
    case PType::I32:
    case PType::U32:
    case PType::F32: return 4;
    case PType::F64: return 8;
  }
  return 1;
}

bool isInteger(PType t) { return t != PType::F32 && t != PType::F64; }

// True when `v` (an integer) is representable in the integer type `t`.
bool inIntegerRange(PType t, double v) {
  switch (t) {
    case PType::I8: return v >= -128 && v <= 127;
    case PType::U8: return v >= 0 && v <= 255;
    case PType::I16: return v >= -32768 && v <= 32767;
    case PType::U16: return v >= 0 && v <= 65535;
    case PType::I32: return v >= -2147483648.0 && v <= 2147483647.0;
    case PType::U32: return v >= 0 && v <= 4294967295.0;
    default: return true;
  }
}

struct Property {
  std::string name;
  bool is_list = false;
  PType count_type = PType::U8;  // list length type
  PType type = PType::F32;       // value (or list item) type
};

struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Property> props;
  int find(std::string_view prop) const {
    for (size_t i = 0; i < props.size(); ++i) {
      if (props[i].name == prop) return static_cast<int>(i);
    }
    return -1;
  }
};

enum class Encoding { Ascii, BinaryLE, BinaryBE };

struct Header {
  Encoding encoding = Encoding::Ascii;
  std::vector<Element> elements;
  std::map<long long, std::string> part_names;  // from `comment part <id> <name>`
  size_t data_offset = 0;                       // first byte after end_header's line
  size_t header_lines = 0;                      // lines in the header (for ascii line numbers)
};

Header parseHeader(std::string_view bytes, const fs::path& path) {
  const std::string subject = path.string();
  RETEX_CHECK_INPUT(bytes.size() >= 4 && bytes.substr(0, 3) == "ply" && (bytes[3] == '\n' || bytes[3] == '\r'),
                    subject, "not a PLY file (missing 'ply' magic line)");
  const size_t end = bytes.find("end_header");
  RETEX_CHECK_INPUT(end != std::string_view::npos, subject, "PLY header has no end_header (truncated or corrupt)");
  const size_t nl = bytes.find('\n', end);
  RETEX_CHECK_INPUT(nl != std::string_view::npos, subject, "PLY header has no end_header line (truncated)");
  Header header;
  header.data_offset = nl + 1;
  const std::string_view text = bytes.substr(0, nl + 1);

  bool have_format = false;
  size_t pos = 0, line_no = 0;
  std::vector<std::string_view> tok;
  while (pos < text.size()) {
    size_t e = text.find('\n', pos);
    if (e == std::string_view::npos) e = text.size();
    std::string_view line = text.substr(pos, e - pos);
    pos = e + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string where = detail::lineSubject(path, line_no);
    detail::splitWhitespace(line, tok);
    if (tok.empty()) continue;
    if (line_no == 1) continue;  // "ply"
    const std::string_view key = tok[0];
    if (key == "format") {
      RETEX_CHECK_INPUT(tok.size() == 3, where, "bad PLY format line");
      if (tok[1] == "ascii") {
        header.encoding = Encoding::Ascii;
      } else if (tok[1] == "binary_little_endian") {
        header.encoding = Encoding::BinaryLE;
      } else if (tok[1] == "binary_big_endian") {
        header.encoding = Encoding::BinaryBE;
      } else {
        throw InvalidInput(fmt::format("unknown PLY format '{}'", sanitized(tok[1])), where);
      }
      have_format = true;
    } else if (key == "comment") {
      // comment part <id> <name...>
      if (tok.size() >= 3 && tok[1] == "part") {
        long long id = 0;
        if (detail::parseInt(tok[2], id)) {
          const size_t after_id = static_cast<size_t>(tok[2].data() + tok[2].size() - line.data());
          const std::string name(detail::trim(line.substr(after_id)));
          RETEX_CHECK_INPUT(validUtf8(name), where, "PLY part name '{}' is not valid UTF-8", sanitized(name));
          header.part_names[id] = name;
        }
      }
    } else if (key == "obj_info") {
      // ignored
    } else if (key == "element") {
      RETEX_CHECK_INPUT(tok.size() == 3, where, "bad PLY element line");
      Element el;
      el.name = sanitized(tok[1]);  // only ever matched against ASCII names, and quoted in messages
      RETEX_CHECK_INPUT(detail::parseInt(tok[2], el.count), where, "bad PLY element count '{}'", sanitized(tok[2]));
      header.elements.push_back(std::move(el));
    } else if (key == "property") {
      RETEX_CHECK_INPUT(!header.elements.empty(), where, "PLY property before any element");
      Property p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.is_list = true;
        RETEX_CHECK_INPUT(typeFromName(tok[2], p.count_type) && isInteger(p.count_type), where,
                          "bad PLY list count type '{}'", sanitized(tok[2]));
        RETEX_CHECK_INPUT(typeFromName(tok[3], p.type), where, "unknown PLY type '{}'", sanitized(tok[3]));
        p.name = sanitized(tok[4]);
      } else {
        RETEX_CHECK_INPUT(tok.size() == 3, where, "bad PLY property line");
        RETEX_CHECK_INPUT(typeFromName(tok[1], p.type), where, "unknown PLY type '{}'", sanitized(tok[1]));
        p.name = sanitized(tok[2]);
      }
      header.elements.back().props.push_back(std::move(p));
    } else if (key == "end_header") {
      break;
    } else {
      throw InvalidInput(fmt::format("unexpected PLY header line '{}'", sanitized(line)), where);
    }
  }
  header.header_lines = line_no;
  RETEX_CHECK_INPUT(have_format, path.string(), "PLY header has no format line");
  return header;
}

// Reads the payload value by value (as double, which holds every PLY integer exactly).
class ValueReader {
 public:
  ValueReader(std::string_view data, Encoding enc, const fs::path& path, size_t first_line)
      : data_(data), enc_(enc), path_(path), line_(first_line) {}

  // Sets the context named in "truncated" errors.
  void context(const Element& el, size_t record) {
    element_ = &el;
    record_ = record;
  }

  double read(PType type) {
    if (enc_ == Encoding::Ascii) return readAscii(type);
    const size_t n = typeSize(type);
    if (pos_ + n > data_.size()) truncated();
    unsigned char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    const bool swap = (enc_ == Encoding::BinaryBE) != (std::endian::native == std::endian::big);
    if (swap) std::reverse(b, b + n);
    switch (type) {
      case PType::I8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
      case PType::U8: return b[0];
      case PType::I16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
      case PType::U16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
      case PType::I32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
      case PType::U32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
      case PType::F32: { float v; std::memcpy(&v, b, 4); return v; }
      case PType::F64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }

  // The error subject: path:line for ascii, path for binary.
  std::string where() const {
    return enc_ == Encoding::Ascii ? detail::lineSubject(path_, line_) : path_.string();
  }
  size_t remaining() const { return data_.size() - pos_; }

  [[noreturn]] void truncated() const {
    throw InvalidInput(fmt::format("truncated PLY file: data ends in element '{}' (record {} of {})",
                                   element_ ? element_->name : "?", record_ + 1, element_ ? element_->count : 0),
                       path_.string());
  }

 private:
  double readAscii(PType type) {
    // Skip whitespace, counting lines.
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= data_.size()) truncated();
    const size_t start = pos_;
    while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    const std::string_view tok = data_.substr(start, pos_ - start);
    double v = 0;
    if (!detail::parseDouble(tok, v)) {
      throw InvalidInput(fmt::format("invalid number '{}' in PLY element '{}'", sanitized(tok), element_ ? sanitized(element_->name) : "?"),
                         where());
    }
    if (isInteger(type) && (!std::isfinite(v) || v != std::floor(v))) {
      throw InvalidInput(fmt::format("expected an integer, got '{}' in PLY element '{}'", sanitized(tok),
                                     element_ ? element_->name : "?"),
                         where());
    }
    // Binary values are in range by construction; ascii ones (list lengths, indices, part
    // ids, later cast to integers) must be too.
    if (isInteger(type) && !inIntegerRange(type, v)) {
      throw InvalidInput(fmt::format("integer '{}' out of range for its PLY type in element '{}'", tok,
                                     element_ ? element_->name : "?"),
                         where());
    }
    return v;
  }

  std::string_view data_;
  Encoding enc_;
  const fs::path& path_;
  size_t pos_ = 0;
  size_t line_;
  const Element* element_ = nullptr;
  size_t record_ = 0;
};

// Smallest number of payload bytes one record of `el` can take (binary).
size_t minRecordBytes(const Element& el) {
  size_t n = 0;
  for (const auto& p : el.props) n += p.is_list ? typeSize(p.count_type) : typeSize(p.type);
  return n;
}

struct UvProps {
  int u = -1, v = -1;
};

UvProps findUvProps(const Element& el) {
  static const std::pair<const char*, const char*> kPairs[] = {
      {"u", "v"}, {"s", "t"}, {"texture_u", "texture_v"}, {"texture_s", "texture_t"}};
  for (const auto& [u, v] : kPairs) {
    const int iu = el.find(u), iv = el.find(v);
    if (iu >= 0 && iv >= 0) return {iu, iv};
  }
  return {};
}

}  // namespace

MeshData parsePly(std::string_view bytes, const fs::path& path) {
  const Header header = parseHeader(bytes, path);
  const std::string subject = path.string();
  const Element* vertex_el = nullptr;
  const Element* face_el = nullptr;
  for (const auto& el : header.elements) {
    if (el.name == "vertex") vertex_el = &el;
    if (el.name == "face") face_el = &el;
  }
  RETEX_CHECK_INPUT(vertex_el, subject, "PLY file has no vertex element");
  RETEX_CHECK_INPUT(face_el && face_el->count > 0, subject, "mesh has no faces (PLY file has no face element)");

  const int ix = vertex_el->find("x"), iy = vertex_el->find("y"), iz = vertex_el->find("z");
  RETEX_CHECK_INPUT(ix >= 0 && iy >= 0 && iz >= 0, subject, "PLY vertex element lacks x, y or z");
  const int inx = vertex_el->find("nx"), iny = vertex_el->find("ny"), inz = vertex_el->find("nz");
  const bool has_normals = inx >= 0 && iny >= 0 && inz >= 0;
  const UvProps uvp = findUvProps(*vertex_el);
  for (int i : {ix, iy, iz, inx, iny, inz, uvp.u, uvp.v}) {
    RETEX_CHECK_INPUT(i < 0 || !vertex_el->props[static_cast<size_t>(i)].is_list, subject,
                      "PLY vertex property '{}' must not be a list", vertex_el->props[static_cast<size_t>(std::max(i, 0))].name);
  }
  int iverts = face_el->find("vertex_indices");
  if (iverts < 0) iverts = face_el->find("vertex_index");
  RETEX_CHECK_INPUT(iverts >= 0 && face_el->props[static_cast<size_t>(iverts)].is_list, subject,
                    "PLY face element has no vertex_indices list");
  RETEX_CHECK_INPUT(isInteger(face_el->props[static_cast<size_t>(iverts)].type), subject,
                    "PLY vertex_indices must have an integer type");
  const int ipart = face_el->find("part");
  if (ipart >= 0) {
    const Property& p = face_el->props[static_cast<size_t>(ipart)];
    RETEX_CHECK_INPUT(!p.is_list && isInteger(p.type), subject, "PLY face property 'part' must be a scalar integer");
  }
  const int itex = face_el->find("texcoord");
  if (itex >= 0) {
    RETEX_CHECK_INPUT(face_el->props[static_cast<size_t>(itex)].is_list, subject,
                      "PLY face property 'texcoord' must be a list");
  }

  MeshData data;
  const size_t nv = vertex_el->count;
  ValueReader in(bytes.substr(header.data_offset), header.encoding, path, header.header_lines);
  if (header.encoding != Encoding::Ascii) {
    size_t need = 0;
    for (const auto& el : header.elements) {
      const size_t rec = minRecordBytes(el);
      RETEX_CHECK_INPUT(rec == 0 || el.count <= in.remaining() / rec, subject,
                        "truncated PLY file: element '{}' declares {} records but the file is too short", el.name,
                        el.count);
      need += rec * el.count;
    }
    RETEX_CHECK_INPUT(need <= in.remaining(), subject,
                      "truncated PLY file: header declares at least {} bytes of data, file has {}", need,
                      in.remaining());
  } else {
    for (const auto& el : header.elements) {
      RETEX_CHECK_INPUT(el.props.empty() || el.count <= in.remaining(), subject,
                        "truncated PLY file: element '{}' declares {} records but the file is too short", el.name,
                        el.count);
    }
  }

  std::vector<long long> raw_parts;
  std::vector<int> corners;
  std::vector<float> face_uv;
  std::vector<double> values;
  for (const auto& el : header.elements) {
    const bool is_vertex = &el == vertex_el, is_face = &el == face_el;
    if (is_vertex) {
      data.positions.reserve(el.count);
      if (has_normals) data.normals.reserve(el.count);
      if (uvp.u >= 0) data.uvs.reserve(el.count);
    }
    if (el.props.empty()) continue;  // nothing stored per record
    values.assign(el.props.size(), 0.0);
    for (size_t r = 0; r < el.count; ++r) {
      in.context(el, r);
      corners.clear();
      face_uv.clear();
      for (size_t k = 0; k < el.props.size(); ++k) {
        const Property& p = el.props[k];
        if (!p.is_list) {
          values[k] = in.read(p.type);
          continue;
        }
        const double count_d = in.read(p.count_type);
        RETEX_CHECK_INPUT(count_d >= 0, in.where(), "negative list length in PLY element '{}'", el.name);
        const size_t count = static_cast<size_t>(count_d);
        const bool vertex_list = is_face && static_cast<int>(k) == iverts;
        const bool tex_list = is_face && static_cast<int>(k) == itex;
        for (size_t j = 0; j < count; ++j) {
          const double v = in.read(p.type);
          if (vertex_list) {
            RETEX_CHECK_INPUT(v >= 0 && v < static_cast<double>(nv), in.where(),
                              "face {} references vertex {} but there are {} vertices", r, v, nv);
            corners.push_back(static_cast<int>(v));
          } else if (tex_list) {
            RETEX_CHECK_INPUT(std::isfinite(v), in.where(), "face {} has a non-finite texture coordinate", r);
            face_uv.push_back(static_cast<float>(v));
          }
        }
      }
      if (is_vertex) {
        const OpenMesh::Vec3f pt(static_cast<float>(values[static_cast<size_t>(ix)]),
                                 static_cast<float>(values[static_cast<size_t>(iy)]),
                                 static_cast<float>(values[static_cast<size_t>(iz)]));
        RETEX_CHECK_INPUT(std::isfinite(pt[0]) && std::isfinite(pt[1]) && std::isfinite(pt[2]), in.where(),
                          "vertex {} has a non-finite coordinate", r);
        data.positions.push_back(pt);
        if (has_normals) {
          const OpenMesh::Vec3f n(static_cast<float>(values[static_cast<size_t>(inx)]),
                                  static_cast<float>(values[static_cast<size_t>(iny)]),
                                  static_cast<float>(values[static_cast<size_t>(inz)]));
          RETEX_CHECK_INPUT(std::isfinite(n[0]) && std::isfinite(n[1]) && std::isfinite(n[2]), in.where(),
                            "vertex {} has a non-finite normal", r);
          data.normals.push_back(n);
        }
        if (uvp.u >= 0) {
          const OpenMesh::Vec2f t(static_cast<float>(values[static_cast<size_t>(uvp.u)]),
                                  static_cast<float>(values[static_cast<size_t>(uvp.v)]));
          RETEX_CHECK_INPUT(std::isfinite(t[0]) && std::isfinite(t[1]), in.where(),
                            "vertex {} has a non-finite texture coordinate", r);
          data.uvs.push_back(t);
        }
      } else if (is_face) {
        RETEX_CHECK_INPUT(corners.size() >= 3, in.where(), "face {} has {} vertices (need at least 3)", r,
                          corners.size());
        std::vector<int> uv_idx, n_idx;
        if (itex >= 0 && !face_uv.empty()) {
          RETEX_CHECK_INPUT(face_uv.size() == 2 * corners.size(), in.where(),
                            "face {} has {} texcoord values for {} corners", r, face_uv.size(), corners.size());
          for (size_t j = 0; j < corners.size(); ++j) {
            uv_idx.push_back(static_cast<int>(data.uvs.size()));
            data.uvs.emplace_back(face_uv[2 * j], face_uv[2 * j + 1]);
          }
        } else if (uvp.u >= 0) {
          uv_idx = corners;  // per-vertex UVs: the UV pool is indexed like the vertices
        }
        if (has_normals) n_idx = corners;
        if (ipart >= 0) {
          const double pv = values[static_cast<size_t>(ipart)];
          RETEX_CHECK_INPUT(pv >= 0, in.where(), "face {} has negative part id {}", r, pv);
          raw_parts.push_back(static_cast<long long>(pv));
        }
        data.addFace(corners, 0, uv_idx, n_idx);
      }
    }
  }
  // Per-vertex and per-corner UVs must not share a pool: per-corner lists came
  // after all vertex UVs only if the vertex element precedes the face element.
  if (uvp.u >= 0 && itex >= 0 && vertex_el > face_el) {
    throw InvalidInput("PLY face element before the vertex element together with UVs is not supported", subject);
  }

  if (ipart >= 0) {
    // Part ids: every used id and every named id, sorted, numbered from 0 (so a
    // file this writer made, with ids 0..n-1, keeps its ids).
    std::set<long long> ids(raw_parts.begin(), raw_parts.end());
    for (const auto& [id, name] : header.part_names) {
      if (id >= 0) ids.insert(id);
    }
    std::map<long long, int> compact;
    for (long long id : ids) {
      compact[id] = static_cast<int>(data.part_names.size());
      auto it = header.part_names.find(id);
      data.part_names.push_back(it != header.part_names.end() && !it->second.empty() ? it->second
                                                                                      : fmt::format("part{}", id));
    }
    data.face_part.resize(raw_parts.size());
    for (size_t f = 0; f < raw_parts.size(); ++f) data.face_part[f] = compact[raw_parts[f]];
  }
  return data;
}

namespace {

template <typename T>
void put(std::string& out, T value) {
  static_assert(std::endian::native == std::endian::little, "binary PLY writer assumes a little-endian host");
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  out.append(b, sizeof(T));
}

}  // namespace

std::string formatPly(const Mesh& mesh, const MeshWriteOptions& options) {
  const TriMesh& tri = mesh.tri;
  const bool normals = options.write_normals && mesh.has_normals;
  bool vertex_uvs = false, corner_uvs = false;
  std::vector<OpenMesh::Vec2f> uv_of_vertex;
  if (options.write_uvs && mesh.has_uvs) {
    // Per-vertex UVs when every corner of a vertex agrees, per-corner lists otherwise.
    uv_of_vertex.assign(tri.n_vertices(), OpenMesh::Vec2f(0, 0));
    std::vector<char> seen(tri.n_vertices(), 0);
    vertex_uvs = true;
    for (auto f : tri.faces()) {
      for (auto h : tri.fh_range(f)) {
        const size_t v = static_cast<size_t>(tri.to_vertex_handle(h).idx());
        const auto& t = tri.texcoord2D(h);
        if (!seen[v]) {
          seen[v] = 1;
          uv_of_vertex[v] = t;
        } else if (uv_of_vertex[v] != t) {
          vertex_uvs = false;
        }
      }
    }
    corner_uvs = !vertex_uvs;
  }

  std::string out = "ply\n";
  out += options.ply_binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += "comment written by retex\n";
  for (int p = 0; p < mesh.partCount(); ++p) {
    std::string name = mesh.part_names[static_cast<size_t>(p)];
    for (char& c : name) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    name = std::string(detail::trim(name));
    out += fmt::format("comment part {} {}\n", p, name.empty() ? fmt::format("part{}", p) : name);
  }
  out += fmt::format("element vertex {}\n", tri.n_vertices());
  out += "property float x\nproperty float y\nproperty float z\n";
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (vertex_uvs) out += "property float s\nproperty float t\n";
  out += fmt::format("element face {}\n", tri.n_faces());
  out += "property list uchar int vertex_indices\nproperty int part\n";
  if (corner_uvs) out += "property list uchar float texcoord\n";
  out += "end_header\n";

  auto it = std::back_inserter(out);
  for (auto v : tri.vertices()) {
    const auto& p = tri.point(v);
    if (options.ply_binary) {
      put(out, p[0]), put(out, p[1]), put(out, p[2]);
      if (normals) {
        const auto& n = tri.normal(v);
        put(out, n[0]), put(out, n[1]), put(out, n[2]);
      }
      if (vertex_uvs) {
        const auto& t = uv_of_vertex[static_cast<size_t>(v.idx())];
        put(out, t[0]), put(out, t[1]);
      }
    } else {
      fmt::format_to(it, "{} {} {}", p[0], p[1], p[2]);
      if (normals) {
        const auto& n = tri.normal(v);
        fmt::format_to(it, " {} {} {}", n[0], n[1], n[2]);
      }
      if (vertex_uvs) {
        const auto& t = uv_of_vertex[static_cast<size_t>(v.idx())];
        fmt::format_to(it, " {} {}", t[0], t[1]);
      }
      out += '\n';
    }
  }
  for (auto f : tri.faces()) {
    const int part = mesh.partOf(f);
    if (options.ply_binary) {
      put<std::uint8_t>(out, 3);
      for (auto h : tri.fh_range(f)) put<std::int32_t>(out, tri.to_vertex_handle(h).idx());
      put<std::int32_t>(out, part);
      if (corner_uvs) {
        put<std::uint8_t>(out, 6);
        for (auto h : tri.fh_range(f)) put(out, tri.texcoord2D(h)[0]), put(out, tri.texcoord2D(h)[1]);
      }
    } else {
      out += '3';
      for (auto h : tri.fh_range(f)) fmt::format_to(it, " {}", tri.to_vertex_handle(h).idx());
      fmt::format_to(it, " {}", part);
      if (corner_uvs) {
        out += " 6";
        for (auto h : tri.fh_range(f)) fmt::format_to(it, " {} {}", tri.texcoord2D(h)[0], tri.texcoord2D(h)[1]);
      }
      out += '\n';
    }
  }
  return out;
}

}  // namespace retex::io
