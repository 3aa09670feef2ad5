#include "mesh_flags.h"

#include <cctype>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/log.h"
#include "core/parse.h"

namespace retex::app {

void addUpFlag(CLI::App* cmd, std::string& up, const std::string& use) {
  cmd->add_option("--up", up,
                  "Mesh up direction: x,y,z or an axis (+z, y, -x); 'auto' detects +Z or +Y from the mesh's base "
                  "(docs/cli.md 'Up axis'). " +
                      use)
      ->capture_default_str();
}

void addCreaseFlag(CLI::App* cmd, double& crease_deg) {
  cmd->add_option("--crease-angle", crease_deg,
                  "Meshes without normals: split the corner normals at edges sharper than this many degrees "
                  "(0 flat, 180 smooth; the file's own normals are kept)")
      ->capture_default_str();
}

cv::Vec3d parseUpDirection(const std::string& text, const std::string& flag) {
  std::string t;
  for (char c : text) t += char(std::tolower(static_cast<unsigned char>(c)));
  if (!t.empty() && t.size() <= 2 && (t.size() == 1 || t[0] == '+' || t[0] == '-')) {
    const char axis = t.back();
    const double sign = t[0] == '-' ? -1 : 1;
    if (axis == 'x') return {sign, 0, 0};
    if (axis == 'y') return {0, sign, 0};
    if (axis == 'z') return {0, 0, sign};
  }
  const std::optional<std::vector<double>> list = parseNumberList(text);
  RETEX_CHECK_INPUT(list.has_value(), flag,
                    "expected auto, an axis (+z, -y, ...) or three finite numbers x,y,z, got '{}'", sanitized(text));
  const std::vector<double>& v = *list;
  for (double x : v)
    RETEX_CHECK_INPUT(std::isfinite(x), flag,
                      "expected auto, an axis (+z, -y, ...) or three finite numbers x,y,z, got '{}'", sanitized(text));
  RETEX_CHECK_INPUT(v.size() == 3, flag, "expected auto, an axis (+z, -y, ...) or three finite numbers x,y,z, got '{}'",
                    sanitized(text));
  const cv::Vec3d r(v[0], v[1], v[2]);
  RETEX_CHECK_INPUT(cv::norm(r) > 1e-12, flag, "up direction must not be zero");
  return r / cv::norm(r);
}

nlohmann::json ResolvedUp::json() const {
  nlohmann::json j = {{"up", {up[0], up[1], up[2]}}, {"up_source", source}};
  if (source == "detected")
    j["up_detection"] = {{"support_z", detection.support_z},
                         {"support_y", detection.support_y},
                         {"ambiguous", detection.ambiguous}};
  return j;
}

ResolvedUp resolveUp(const std::string& text, const io::Mesh& mesh, const std::string& mesh_name,
                     const std::string& flag) {
  ResolvedUp r;
  if (!text.empty() && text != "auto") {
    r.up = parseUpDirection(text, flag);
    r.source = flag;
    return r;
  }
  r.detection = geom::detectUp(mesh);
  r.up = r.detection.up;
  r.source = "detected";
  r.mesh_name = mesh_name;
  r.flag = flag;
  return r;
}

void ResolvedUp::report() const {
  if (source != "detected") return;
  if (detection.ambiguous)
    log().warn("{}: up direction is ambiguous, used {}; pass {} to choose", mesh_name, detection.describe(), flag);
  else
    log().info("{}: up direction {} detected ({} to override)", mesh_name, detection.describe(), flag);
}

void applyCreaseAngle(io::Mesh& mesh, double crease_deg, const std::string& flag) {
  RETEX_CHECK_INPUT(std::isfinite(crease_deg) && crease_deg >= 0 && crease_deg <= 180, flag,
                    "crease angle must be in [0, 180] degrees, got {}", crease_deg);
  if (!mesh.has_normals && crease_deg != mesh.crease_angle_deg) mesh.updateNormals(crease_deg);
}

}  // namespace retex::app
