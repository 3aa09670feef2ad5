#include "io/volume_model.h"

#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace retex::io {

namespace {

using nlohmann::json;

constexpr const char* kFormat = "retex-volume-model";

struct Reader {
  const std::string& subject;

  const json& field(const json& obj, const char* key, const std::string& where) const {
    RETEX_CHECK_INPUT(obj.contains(key), subject, "{} has no \"{}\"", where, key);
    return obj.at(key);
  }
  std::string string(const json& v, const std::string& what, bool allow_empty = false) const {
    RETEX_CHECK_INPUT(v.is_string(), subject, "{} must be a string, got {}", what, v.type_name());
    std::string s = v.get<std::string>();
    RETEX_CHECK_INPUT(allow_empty || !s.empty(), subject, "{} is empty", what);
    RETEX_CHECK_INPUT(s.size() <= 4096 && s.find('\0') == std::string::npos, subject, "{} is not a plain name", what);
    return s;
  }
  float number(const json& v, const std::string& what) const {
    RETEX_CHECK_INPUT(v.is_number(), subject, "{} must be a number, got {}", what, v.type_name());
    const double d = v.get<double>();
    RETEX_CHECK_INPUT(std::isfinite(d) && std::fabs(d) <= 1.0e7, subject, "{} must be finite and within +-1e7, got {}",
                      what, d);
    return float(d);
  }
  int integer(const json& v, const std::string& what) const {
    RETEX_CHECK_INPUT(v.is_number_integer(), subject, "{} must be an integer", what);
    const auto i = v.get<std::int64_t>();
    RETEX_CHECK_INPUT(i >= 0 && i <= 1000000, subject, "{} must be in [0, 1000000], got {}", what, i);
    return int(i);
  }
  const json& array(const json& v, const std::string& what, std::size_t min_size, std::size_t max_size = 100000) const {
    RETEX_CHECK_INPUT(v.is_array(), subject, "{} must be an array, got {}", what, v.type_name());
    RETEX_CHECK_INPUT(v.size() >= min_size && v.size() <= max_size, subject, "{} must have {} to {} entries, got {}", what,
                      min_size, max_size, v.size());
    return v;
  }
  cv::Vec3f vec3(const json& v, const std::string& what) const {
    array(v, what, 3, 3);
    return {number(v[0], what), number(v[1], what), number(v[2], what)};
  }
  std::vector<cv::Point2f> stroke2(const json& v, const std::string& what) const {
    std::vector<cv::Point2f> out;
    for (const json& p : array(v, what, 2)) {
      array(p, what + " point", 2, 2);
      out.push_back({number(p[0], what), number(p[1], what)});
    }
    return out;
  }
  VolumeBound bound(const json& v, const std::string& what) const {
    RETEX_CHECK_INPUT(v.is_object(), subject, "{} must be an object with \"surface\" or \"points\"", what);
    VolumeBound b;
    RETEX_CHECK_INPUT(v.contains("surface") != v.contains("points"), subject,
                      "{} must have exactly one of \"surface\" and \"points\"", what);
    if (v.contains("surface")) {
      b.surface = string(v.at("surface"), what + ".surface");
      if (v.contains("part")) b.part = string(v.at("part"), what + ".part");
    } else {
      for (const json& p : array(v.at("points"), what + ".points", 1)) b.points.push_back(vec3(p, what + ".points"));
    }
    return b;
  }
};

json strokeJson(const std::vector<cv::Point2f>& s) {
  json a = json::array();
  for (const auto& p : s) a.push_back({p.x, p.y});
  return a;
}
json vecJson(const cv::Vec3f& v) { return json::array({v[0], v[1], v[2]}); }
json boundJson(const VolumeBound& b) {
  if (!b.surface.empty()) {
    json j = {{"surface", b.surface}};
    if (!b.part.empty()) j["part"] = b.part;
    return j;
  }
  json a = json::array();
  for (const auto& p : b.points) a.push_back(vecJson(p));
  return {{"points", a}};
}

}  // namespace

VolumeTexture parseVolumeTexture(const std::string& name, const std::string& subject) {
  if (name == "isotropic") return VolumeTexture::Isotropic;
  if (name == "layered") return VolumeTexture::Layered;
  if (name == "oriented") return VolumeTexture::Oriented;
  throw InvalidInput(fmt::format("unknown texture type '{}' (isotropic, layered, oriented)", name), subject);
}

const char* volumeTextureName(VolumeTexture t) {
  switch (t) {
    case VolumeTexture::Isotropic: return "isotropic";
    case VolumeTexture::Layered: return "layered";
    case VolumeTexture::Oriented: return "oriented";
  }
  return "?";
}

VolumeModel parseVolumeModel(std::string_view text, const std::string& subject) {
  json j;
  try {
    j = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {
    throw InvalidInput(fmt::format("model file is not valid JSON: {}", e.what()), subject);
  }
  const Reader rd{subject};
  RETEX_CHECK_INPUT(j.is_object(), subject, "model file must be a JSON object");
  RETEX_CHECK_INPUT(rd.string(rd.field(j, "format", "model file"), "\"format\"") == kFormat, subject,
                    "\"format\" must be \"{}\"", kFormat);
  const json& ver = rd.field(j, "version", "model file");
  RETEX_CHECK_INPUT(ver.is_number_integer() && ver.get<std::int64_t>() == 1, subject, "\"version\" must be 1");
  VolumeModel m;
  std::set<std::string> names;
  const json& regions = rd.array(rd.field(j, "regions", "model file"), "\"regions\"", 1, 256);
  for (std::size_t i = 0; i < regions.size(); ++i) {
    const json& r = regions[i];
    const std::string where = fmt::format("region {}", i);
    RETEX_CHECK_INPUT(r.is_object(), subject, "{} must be an object", where);
    VolumeRegion g;
    g.name = rd.string(rd.field(r, "name", where), where + ".name");
    RETEX_CHECK_INPUT(names.insert(g.name).second, subject, "two regions are called '{}'", g.name);
    const std::string w = fmt::format("region '{}'", g.name);
    g.mesh = rd.string(rd.field(r, "mesh", w), w + ".mesh");
    if (r.contains("parent") && !r.at("parent").is_null()) g.parent = rd.string(r.at("parent"), w + ".parent");
    RETEX_CHECK_INPUT(g.parent != g.name, subject, "{} is its own parent", w);
    g.type = parseVolumeTexture(rd.string(rd.field(r, "type", w), w + ".type"), subject);
    g.image = rd.string(rd.field(r, "image", w), w + ".image");
    if (r.contains("rect")) {
      const json& a = rd.array(r.at("rect"), w + ".rect", 4, 4);
      g.rect = cv::Rect(rd.integer(a[0], w + ".rect"), rd.integer(a[1], w + ".rect"), rd.integer(a[2], w + ".rect"),
                        rd.integer(a[3], w + ".rect"));
      RETEX_CHECK_INPUT(g.rect.width >= 1 && g.rect.height >= 1, subject, "{}.rect must have a positive size", w);
    }
    if (r.contains("color")) {
      g.color = rd.vec3(r.at("color"), w + ".color");
      for (int c = 0; c < 3; ++c)
        RETEX_CHECK_INPUT(g.color[c] >= 0 && g.color[c] <= 1, subject, "{}.color must be in [0, 1]", w);
    }
    if (g.type == VolumeTexture::Layered) {
      const json& lay = rd.field(r, "layered", w);
      RETEX_CHECK_INPUT(lay.is_object(), subject, "{}.layered must be an object", w);
      const json& strokes = rd.array(rd.field(lay, "strokes", w + ".layered"), w + ".layered.strokes", 2, 2);
      g.stroke0 = rd.stroke2(strokes[0], w + ".layered.strokes[0]");
      g.stroke1 = rd.stroke2(strokes[1], w + ".layered.strokes[1]");
      const json& bounds = rd.array(rd.field(lay, "bounds", w + ".layered"), w + ".layered.bounds", 2, 2);
      g.bound0 = rd.bound(bounds[0], w + ".layered.bounds[0]");
      g.bound1 = rd.bound(bounds[1], w + ".layered.bounds[1]");
    }
    if (g.type == VolumeTexture::Oriented) {
      const json& ori = rd.field(r, "oriented", w);
      RETEX_CHECK_INPUT(ori.is_object(), subject, "{}.oriented must be an object", w);
      for (const json& a : rd.array(rd.field(ori, "arrows", w + ".oriented"), w + ".oriented.arrows", 1, 4096)) {
        RETEX_CHECK_INPUT(a.is_object(), subject, "{} arrows must be objects with \"at\" and \"dir\"", w);
        VolumeArrow arrow{rd.vec3(rd.field(a, "at", w + " arrow"), w + " arrow.at"),
                          rd.vec3(rd.field(a, "dir", w + " arrow"), w + " arrow.dir")};
        RETEX_CHECK_INPUT(cv::norm(arrow.dir) > 1e-6, subject, "{} has an arrow of zero length", w);
        g.arrows.push_back(arrow);
      }
    }
    m.regions.push_back(std::move(g));
  }
  for (const VolumeRegion& g : m.regions) {
    RETEX_CHECK_INPUT(g.parent.empty() || names.count(g.parent), subject, "region '{}' has an unknown parent '{}'", g.name,
                      g.parent);
    for (const VolumeBound* b : {&g.bound0, &g.bound1})
      RETEX_CHECK_INPUT(b->surface.empty() || names.count(b->surface), subject,
                        "region '{}' has a bound on an unknown surface '{}'", g.name, b->surface);
  }
  try {
    (void)volumeRegionDepths(m);  // parent cycles
  } catch (const InvalidInput& e) {
    throw InvalidInput(e.message(), subject);
  }
  return m;
}

std::vector<int> volumeRegionDepths(const VolumeModel& model) {
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < model.regions.size(); ++i) index[model.regions[i].name] = i;
  std::vector<int> depth(model.regions.size(), 0);
  for (std::size_t i = 0; i < model.regions.size(); ++i) {
    std::size_t at = i;
    int d = 0;
    while (!model.regions[at].parent.empty()) {
      const auto it = index.find(model.regions[at].parent);
      RETEX_CHECK_INPUT(it != index.end(), model.regions[at].name, "unknown parent '{}'", model.regions[at].parent);
      at = it->second;
      RETEX_CHECK_INPUT(++d <= int(model.regions.size()), model.regions[i].name,
                        "region '{}' is in a parent cycle", model.regions[i].name);
    }
    depth[i] = d;
  }
  return depth;
}

std::string formatVolumeModel(const VolumeModel& model) {
  json regions = json::array();
  for (const VolumeRegion& g : model.regions) {
    json r = {{"name", g.name}, {"mesh", g.mesh}, {"type", volumeTextureName(g.type)}, {"image", g.image}};
    r["parent"] = g.parent.empty() ? json(nullptr) : json(g.parent);
    if (g.rect.width > 0) r["rect"] = {g.rect.x, g.rect.y, g.rect.width, g.rect.height};
    r["color"] = vecJson(g.color);
    if (g.type == VolumeTexture::Layered)
      r["layered"] = {{"strokes", {strokeJson(g.stroke0), strokeJson(g.stroke1)}},
                      {"bounds", {boundJson(g.bound0), boundJson(g.bound1)}}};
    if (g.type == VolumeTexture::Oriented) {
      json arrows = json::array();
      for (const VolumeArrow& a : g.arrows) arrows.push_back({{"at", vecJson(a.at)}, {"dir", vecJson(a.dir)}});
      r["oriented"] = {{"arrows", arrows}};
    }
    regions.push_back(r);
  }
  const json j = {{"format", kFormat}, {"version", 1}, {"regions", regions}};
  return j.dump(2) + "\n";
}

}  // namespace retex::io
