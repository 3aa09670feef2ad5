#pragma once
// Shape -> shape transfer (Wang et al. 2016 §5): the base textures of one transfer output
// (pipeline.h) carried over to other meshes M of a co-aligned model collection.
//
// Per mesh M:
//  1. match: each part of M takes the material group of a part of S: the S part with the
//     same name (exact, then case-insensitive) when there is one, else the S part nearest
//     by position and size in the two meshes' normalized frames (each mesh's bounding box
//     centred and scaled to unit diagonal; distance = |centre difference| + |extent
//     difference|, both 3-vectors of the part's bounding box).
//  2. parameterize: per-part UV charts (geom::computeUvCharts) with each chart's dominant
//     up-direction found by area-weighted RANSAC of the projected up vector (20°; forward
//     on faces perpendicular to up) and rotated to +v, the texture's up, as on S. The
//     charts of a part are turned by its group's texture rotations (texture_rotation_degrees
//     and texture_rotation_forward_degrees of groups.json), as on S. The
//     texel density is S's scaled by radius(S) / radius(M) (bounding spheres), so a texture
//     covers the same fraction of a larger or smaller object; `absolute_scale` keeps S's.
//  3. atlas: every chart filled from its group's base texture (wrapping), as on S.
//  4. outputs in out_dir: shape.glb, shape.obj + shape.mtl + atlas PNGs, renders/
//     estimated_view.png (S's camera reframed to M) and renders/novel_view.png (turntable
//     frame 3, as the transfer writes), parts.json (the match of every part), summary.json.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "io/mesh.h"

namespace retex::transfer {

namespace fs = std::filesystem;

// One material group of a transfer output (textures/groups.json + its PNG).
struct GroupTexture {
  int id = 0;
  std::string file;                  // e.g. "group_0.png"
  cv::Mat texture;                   // RGB CV_32FC3 in [0, 1]
  std::vector<std::string> parts;    // S's part names
  cv::Vec3d up{0, 0, 1};
  double texels_per_unit = 0;
  double rotation_deg = 0;           // texture_rotation_degrees: the texture's turn against the chart up (orientation.h)
  double forward_rotation_deg = 0;   // texture_rotation_forward_degrees: the same on faces that map forward
  bool plain = false;                // a plain-colour group (its texture is that colour)
};

// What `retex propagate --from DIR` reads: S with its part names, the photo's camera and
// the material groups.
struct TransferOutput {
  fs::path dir;
  io::Mesh shape;                    // DIR/shape.obj
  geom::Camera camera;               // DIR/camera.json
  std::vector<GroupTexture> groups;  // DIR/textures/groups.json, in id order
  std::vector<int> group_of_part;    // per part of `shape`: index into groups
  cv::Vec3d up{0, 0, 1};             // the groups' up (they share one)
  double texels_per_unit = 0;        // S's texel density
};

// Reads a transfer output folder. InvalidInput (subject "from") for a missing or corrupt
// file, a group naming a part S does not have, or a part of S in no group.
TransferOutput loadTransferOutput(const fs::path& dir);

// Per part of M (no photo to tell the outside): 1 when the part's faces are wound inward
// against its own area centroid, i.e. Σ area · n·(c_face − c_part) < −½ Σ |…| (three times
// the signed volume for a closed part); 0 for outward and for flat or open parts the sum
// cannot decide. Mirrors the part's charts like the transfer's right-direction flip.
std::vector<char> inwardWoundParts(const io::Mesh& mesh);

struct PartMatch {
  int part = 0;                      // part of M
  int source_part = -1;              // matched part of S
  int group = 0;                     // index into TransferOutput::groups
  std::string by;                    // "name" or "position"
  double distance = 0;               // the position/size distance (0 for a name match)
};

// The matching of step 1. Parts of M without faces are matched too (by name, else to S's
// largest part). InvalidInput (subject "shape") for an empty mesh.
std::vector<PartMatch> matchParts(const io::Mesh& source, const std::vector<int>& group_of_source_part,
                                  const io::Mesh& target);

struct PropagateOptions {
  bool absolute_scale = false;       // keep S's texels per unit instead of scaling by the object size
  std::uint64_t seed = 0;            // UV RANSAC seed
  bool clean_output = false;         // empty a previous output folder (default: add to it, keeping other meshes)
  void check() const {}
};

struct PropagateResult {
  std::string name;                  // the output subfolder (mesh stem)
  std::vector<PartMatch> parts;
  double texels_per_unit = 0;
  int atlas_width = 0, atlas_height = 0, charts = 0;
  nlohmann::json summary;            // the summary.json written
};

// Steps 1-4 for one mesh, writing into `out_dir` (created; must not hold other files).
PropagateResult propagateToShape(cl::Context& ctx, const TransferOutput& from, const io::Mesh& mesh,
                                 const std::string& name, const PropagateOptions& options, const fs::path& out_dir);

// Every mesh into out_root/<name>/ plus out_root/summary.json, written in a temporary
// sibling renamed onto out_root at the end (out_root: absent, empty, or a previous
// propagate output; InvalidInput subject "output" otherwise). Names must be unique
// (InvalidInput subject "shapes").
struct NamedMesh {
  std::string name;
  std::string source;                // the file it was read from (for the summary)
  const io::Mesh* mesh = nullptr;
};
nlohmann::json runPropagate(cl::Context& ctx, const TransferOutput& from, const std::vector<NamedMesh>& meshes,
                            const PropagateOptions& options, const fs::path& out_root);

}  // namespace retex::transfer
