#pragma once
// The mesh conventions every command shares (issue 19): one --up, one default (detected
// from the mesh, geom/up_axis.h), and --crease-angle for the corner normals of meshes
// without normals (io/mesh.h). docs/cli.md "Up axis and normals".
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "geom/up_axis.h"
#include "io/mesh.h"

namespace retex::app {

// Adds --up (default "auto") to `cmd`; `use` says what it does for this command.
void addUpFlag(CLI::App* cmd, std::string& up, const std::string& use);
// Adds --crease-angle DEG (default 30) to `cmd`.
void addCreaseFlag(CLI::App* cmd, double& crease_deg);

// "x,y,z" (three finite numbers, not all zero) or an axis "+z", "z", "-y", ...; unit
// result. InvalidInput naming `flag` otherwise. ("auto" is resolveUp's business.)
cv::Vec3d parseUpDirection(const std::string& text, const std::string& flag = "--up");

struct ResolvedUp {
  cv::Vec3d up{0, 0, 1};
  std::string source;          // "--up" or "detected"
  geom::UpDetection detection; // when detected
  std::string mesh_name, flag; // for report()
  nlohmann::json json() const; // {"up": [x,y,z], "up_source": ..., "up_detection": {...}}
  // Logs a detection (info; a warning when ambiguous). Commands call it once the work has
  // succeeded, so a failing run's first line stays its error.
  void report() const;
};
// --up text: "auto" (or empty) detects from `mesh`, anything else is parsed. `mesh_name`
// names the mesh in report()'s line.
ResolvedUp resolveUp(const std::string& text, const io::Mesh& mesh, const std::string& mesh_name,
                     const std::string& flag = "--up");

// Checks --crease-angle ([0, 180], InvalidInput naming `flag`) and re-splits the corner
// normals of a mesh that has none of its own (file normals are kept).
void applyCreaseAngle(io::Mesh& mesh, double crease_deg, const std::string& flag = "--crease-angle");

}  // namespace retex::app
