#pragma once
// Stage 4 of the photo -> shape transfer (Wang et al. 2016, §4.2): material groups of S's parts.
//
//  1. Mirror-symmetric parts (geom::symmetricPartGroups) start in one group (use_symmetry).
//  2. Two parts are merged when at least min_successes registrations between a patch of
//     one and a patch of the other succeeded (stage 3); merging is transitive (union-find).
//  3. Groups with no patch at all:
//     - not visible in the photo (no pixel of the render's part map inside the mask):
//       joined like a large part (below), reason "invisible";
//     - thin (no disc of radius thin_radius fits in its visible pixels, so no patch could
//       grow there): a plain-colour group, the mean photo colour of its visible pixels
//       (eroded by one pixel when that leaves any; the render of S under the estimated camera
//       is the silhouette-to-silhouette correspondence here, see docs/transfer.md), reason "thin";
//     - otherwise large: joins, among the patched groups it touches (geom::partAdjacency),
//       the one with the largest patch; touching none, the patched group with the largest
//       patch overall; reason "adjacent" / "largest". Beyond the paper: a visible part joins
//       only when its colours agree with the target group's: the intersection of the two
//       CIELab histograms (8 L x 12 a x 12 b bins) of its visible pixels and of the photo
//       inside the target's patch squares is at least join_min_color_overlap; otherwise it
//       becomes a plain-colour group, reason "unlike" (a wooden frame next to a patterned
//       cushion must not take the cushion's texture, as the paper's rule would give it).
//     With no patched group at all every part becomes a plain-colour group (invisible parts:
//     the mean colour of the whole mask).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "geom/mesh_ops.h"
#include "io/mesh.h"
#include "pipelines/transfer/patches.h"
#include "pipelines/transfer/register.h"

namespace retex::transfer {

struct GroupingOptions {
  int min_successes = 1;                 // successful registrations between two parts' patches that merge them (>= 1)
  double thin_radius = 10.0;             // a patchless part is thin when no disc of this radius (px) fits in its visible pixels (> 0)
  double join_min_color_overlap = 0.3;   // colour-histogram intersection a large visible patchless part needs to join a group (0 = no check)
  bool use_symmetry = true;              // mirror-symmetric parts start in one group
  geom::SymmetryOptions symmetry;        // how mirror pairs are found
  geom::PartAdjacencyOptions adjacency;  // how touching parts are found
  void check() const;                    // throws InvalidArgument naming the field
};

struct MaterialGroup {
  std::vector<int> parts;      // part ids, sorted
  std::vector<int> patches;    // indices into the patch list, largest square first
  int largest_patch = -1;      // index of the largest patch (-1 for a plain-colour group)
  bool plain = false;          // no texture: the group is drawn in plain_color
  cv::Vec3f plain_color{0, 0, 0};  // mean photo colour (the photo's encoding, RGB) when plain
};

struct Grouping {
  std::vector<MaterialGroup> groups;   // ordered by their smallest part id
  std::vector<int> group_of_part;      // group index per part
  std::vector<std::string> reason;     // per part: "patched", "mirror", "registered", "thin", "adjacent", "largest", "unlike", "invisible", "plain"
};

// `patches` / `graph` from stages 2-3 (graph indices refer to `patches`); `photo` CV_32FC3,
// `mask` CV_8UC1 and `part_map` CV_32SC1 (the rasterizer's part ids under the photo's
// camera, -1 = none) of one size. InvalidInput for mismatched sizes or part ids.
Grouping groupMaterials(const io::Mesh& mesh, const std::vector<Patch>& patches, const RegistrationGraph& graph,
                        const cv::Mat& photo, const cv::Mat& mask, const cv::Mat& part_map,
                        const GroupingOptions& options = {});

}  // namespace retex::transfer
