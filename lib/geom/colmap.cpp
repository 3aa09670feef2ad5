#include "geom/colmap.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/memory.h"

namespace retex::geom {

namespace {

// The lines of `text` (LF or CRLF), without a last empty one after a final newline.
std::vector<std::string_view> splitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t nl = text.find('\n', start);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view line = text.substr(start, nl - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = nl + 1;
  }
  return lines;
}

bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isSpace(line[i])) ++i;
    size_t j = i;
    while (j < line.size() && !isSpace(line[j])) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

bool blank(std::string_view line) { return tokens(line).empty(); }
bool comment(std::string_view line) {
  const auto t = tokens(line);
  return !t.empty() && t[0].front() == '#';
}

// Line numbers are 1-based in messages.
template <typename T>
T integer(std::string_view token, const std::string& what, size_t line, const std::string& subject) {
  T v{};
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  RETEX_CHECK_INPUT(ec == std::errc() && end == token.data() + token.size(), subject,
                    "line {}: {} must be an integer, got '{}'", line, what, sanitized(token));
  return v;
}

double real(std::string_view token, const std::string& what, size_t line, const std::string& subject) {
  double v = 0;
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  RETEX_CHECK_INPUT(ec == std::errc() && end == token.data() + token.size() && std::isfinite(v), subject,
                    "line {}: {} must be a finite number, got '{}'", line, what, sanitized(token));
  return v;
}

struct ModelInfo {
  const char* name;
  int params;        // parameter count
  bool single_focal; // f (one focal length) or fx, fy
};

// The models read as a pinhole (the leading parameters; the rest is distortion).
constexpr ModelInfo kModels[] = {{"SIMPLE_PINHOLE", 3, true}, {"PINHOLE", 4, false},     {"SIMPLE_RADIAL", 4, true},
                                 {"RADIAL", 5, true},         {"OPENCV", 8, false},      {"FULL_OPENCV", 12, false}};
// Models refused (no pinhole approximation), with their parameter counts.
constexpr ModelInfo kRefused[] = {{"SIMPLE_RADIAL_FISHEYE", 4, true}, {"RADIAL_FISHEYE", 5, true},
                                  {"OPENCV_FISHEYE", 8, false},       {"FOV", 5, false},
                                  {"THIN_PRISM_FISHEYE", 12, false}};

const ModelInfo* findModel(std::string_view name, bool* refused) {
  for (const auto& m : kModels)
    if (name == m.name) return &m;
  for (const auto& m : kRefused)
    if (name == m.name) {
      *refused = true;
      return &m;
    }
  return nullptr;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

}  // namespace

std::map<long, ColmapCamera> parseColmapCameras(std::string_view text, const std::string& subject) {
  std::map<long, ColmapCamera> cameras;
  const auto lines = splitLines(text);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (blank(lines[i]) || comment(lines[i])) continue;
    const size_t ln = i + 1;
    const auto t = tokens(lines[i]);
    RETEX_CHECK_INPUT(t.size() >= 4, subject, "line {}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS..., got {} fields",
                      ln, t.size());
    ColmapCamera c;
    c.id = integer<long>(t[0], "CAMERA_ID", ln, subject);
    c.model = std::string(t[1]);
    bool refused = false;
    const ModelInfo* m = findModel(t[1], &refused);
    RETEX_CHECK_INPUT(m != nullptr, subject, "line {}: unknown camera model '{}'", ln, sanitized(t[1]));
    c.width = integer<int>(t[2], "WIDTH", ln, subject);
    c.height = integer<int>(t[3], "HEIGHT", ln, subject);
    RETEX_CHECK_INPUT(c.width >= 1 && c.height >= 1 && c.width <= kMaxImageSide && c.height <= kMaxImageSide, subject,
                      "line {}: image size {}x{} is outside 1..{} per side (the limit of --size)", ln, c.width,
                      c.height, kMaxImageSide);
    RETEX_CHECK_INPUT(t.size() == size_t(4 + m->params), subject, "line {}: a {} camera has {} parameters, got {}", ln,
                      m->name, m->params, t.size() - 4);
    for (size_t k = 4; k < t.size(); ++k) c.params.push_back(real(t[k], fmt::format("parameter {}", k - 3), ln, subject));
    RETEX_CHECK_INPUT(!cameras.count(c.id), subject, "line {}: camera {} is defined twice", ln, c.id);
    cameras.emplace(c.id, std::move(c));
  }
  return cameras;
}

std::vector<ColmapImage> parseColmapImages(std::string_view text, const std::string& subject) {
  std::vector<ColmapImage> images;
  std::set<long> ids;
  const auto lines = splitLines(text);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (blank(lines[i]) || comment(lines[i])) continue;
    const size_t ln = i + 1;
    const auto t = tokens(lines[i]);
    RETEX_CHECK_INPUT(t.size() >= 10, subject,
                      "line {}: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, got {} fields", ln, t.size());
    ColmapImage im;
    im.id = integer<long>(t[0], "IMAGE_ID", ln, subject);
    static const char* kQ[] = {"QW", "QX", "QY", "QZ"};
    static const char* kT[] = {"TX", "TY", "TZ"};
    for (int k = 0; k < 4; ++k) im.q[k] = real(t[size_t(1 + k)], kQ[k], ln, subject);
    for (int k = 0; k < 3; ++k) im.t[k] = real(t[size_t(5 + k)], kT[k], ln, subject);
    im.camera_id = integer<long>(t[8], "CAMERA_ID", ln, subject);
    // NAME: the rest of the line (a name may hold spaces), trailing blanks dropped.
    const std::string_view line = lines[i];
    size_t from = size_t(t[9].data() - line.data());
    size_t to = line.size();
    while (to > from && isSpace(line[to - 1])) --to;
    im.name = std::string(line.substr(from, to - from));
    RETEX_CHECK_INPUT(validUtf8(im.name), subject, "line {}: image name '{}' is not UTF-8", ln, sanitized(im.name));
    RETEX_CHECK_INPUT(ids.insert(im.id).second, subject, "line {}: image {} is listed twice", ln, im.id);
    // The next line holds its 2D points: X Y POINT3D_ID triples (empty when it has none).
    RETEX_CHECK_INPUT(i + 1 < lines.size(), subject,
                      "line {}: image {} has no 2D-points line after it (the file is truncated)", ln, im.id);
    ++i;
    const auto p = tokens(lines[i]);
    RETEX_CHECK_INPUT(p.size() % 3 == 0, subject,
                      "line {}: the 2D points of image {} must be X Y POINT3D_ID triples, got {} fields", i + 1, im.id,
                      p.size());
    for (size_t k = 0; k < p.size(); k += 3) {
      real(p[k], "X", i + 1, subject);
      real(p[k + 1], "Y", i + 1, subject);
      integer<long>(p[k + 2], "POINT3D_ID", i + 1, subject);
    }
    images.push_back(std::move(im));
  }
  return images;
}

Camera colmapCamera(const std::map<long, ColmapCamera>& cameras, const ColmapImage& image, const std::string& subject) {
  const auto it = cameras.find(image.camera_id);
  RETEX_CHECK_INPUT(it != cameras.end(), subject, "image '{}' refers to camera {}, which is not in the model",
                    sanitized(image.name), image.camera_id);
  const ColmapCamera& c = it->second;
  bool refused = false;
  const ModelInfo* m = findModel(c.model, &refused);
  RETEX_CHECK_INPUT(m != nullptr && !refused, subject,
                    "camera {} is a {} camera: fisheye and other non-pinhole models are not supported (SIMPLE_PINHOLE, "
                    "PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV are)",
                    c.id, sanitized(c.model));
  RETEX_CHECK_INPUT(c.params.size() == size_t(m->params), subject, "camera {}: a {} camera has {} parameters, got {}",
                    c.id, m->name, m->params, c.params.size());
  Camera cam;
  cam.width = c.width;
  cam.height = c.height;
  const double fx = c.params[0], fy = m->single_focal ? c.params[0] : c.params[1];
  const size_t pp = m->single_focal ? 1 : 2;  // index of cx
  cam.K = cv::Matx33d(fx, 0, c.params[pp], 0, fy, c.params[pp + 1], 0, 0, 1);
  std::vector<double> distortion(c.params.begin() + long(pp + 2), c.params.end());
  if (std::any_of(distortion.begin(), distortion.end(), [](double d) { return d != 0; }))
    log().warn("COLMAP camera {} ({}) has distortion [{}], which is ignored: retex cameras are pinholes ({})", c.id,
               c.model, fmt::join(distortion, ", "), subject);
  const double n = std::sqrt(image.q.dot(image.q));
  RETEX_CHECK_INPUT(std::isfinite(n) && n > 1e-12, subject, "image '{}': the quaternion is zero",
                    sanitized(image.name));
  const double w = image.q[0] / n, x = image.q[1] / n, y = image.q[2] / n, z = image.q[3] / n;
  cam.R = cv::Matx33d(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
                      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),  //
                      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y));
  cam.t = image.t;
  cam.check(subject);
  return cam;
}

std::optional<ColmapSource> colmapSource(const std::string& spec, const std::string& image, const std::string& flag) {
  std::error_code ec;
  fs::path path = spec;
  std::string name;
  if (!fs::exists(path, ec)) {
    const size_t hash = spec.rfind('#');
    if (hash != std::string::npos) {
      path = spec.substr(0, hash);
      name = spec.substr(hash + 1);
    }
  }
  const bool dir = fs::is_directory(path, ec);
  if (!dir && lower(path.extension().string()) != ".txt") return std::nullopt;
  RETEX_CHECK_INPUT(name.empty() || image.empty(), "--camera-image",
                    "the image is chosen twice: by '#{}' in {} and by --camera-image", sanitized(name), flag);
  RETEX_CHECK_INPUT(name.empty() || spec.back() != '#', flag, "no image name after '#' in '{}'", sanitized(spec));
  ColmapSource s;
  if (dir) {
    s.cameras = path / "cameras.txt";
    s.images = path / "images.txt";
  } else if (path.filename() == "cameras.txt") {
    s.cameras = path;
    s.images = path.parent_path() / "images.txt";
  } else {
    s.images = path;
    s.cameras = path.parent_path() / "cameras.txt";
  }
  s.image = name.empty() ? image : name;
  return s;
}

Camera readColmapCamera(const ColmapSource& source) {
  const std::string images_subject = source.images.string(), cameras_subject = source.cameras.string();
  const std::vector<ColmapImage> images = parseColmapImages(readFile(source.images), images_subject);
  const std::map<long, ColmapCamera> cameras = parseColmapCameras(readFile(source.cameras), cameras_subject);
  RETEX_CHECK_INPUT(!images.empty(), images_subject, "the model holds no image");
  auto someNames = [&] {
    std::string list;
    for (size_t i = 0; i < images.size() && i < 5; ++i) list += (i ? ", " : "") + sanitized(images[i].name);
    if (images.size() > 5) list += ", ...";
    return list;
  };
  const ColmapImage* chosen = nullptr;
  if (source.image.empty()) {
    RETEX_CHECK_INPUT(images.size() == 1, images_subject,
                      "the model holds {} images ({}): choose one with --camera-image NAME or --camera PATH#NAME",
                      images.size(), someNames());
    chosen = &images[0];
  } else {
    for (const auto& im : images)
      if (im.name == source.image) chosen = &im;
    if (!chosen) {  // the name without COLMAP's image subfolders
      int matches = 0;
      for (const auto& im : images)
        if (fs::path(im.name).filename() == source.image) {
          chosen = &im;
          ++matches;
        }
      RETEX_CHECK_INPUT(matches <= 1, images_subject, "{} images are named '{}' (in different folders): give the full name",
                        matches, sanitized(source.image));
    }
    RETEX_CHECK_INPUT(chosen != nullptr, images_subject, "no image named '{}' in the model ({} images: {})",
                      sanitized(source.image), images.size(), someNames());
  }
  RETEX_CHECK_INPUT(cameras.count(chosen->camera_id), images_subject,
                    "image '{}' refers to camera {}, which is not in {}", sanitized(chosen->name), chosen->camera_id,
                    cameras_subject);
  return colmapCamera(cameras, *chosen, cameras_subject);
}

}  // namespace retex::geom
