#pragma once
// The mesh's segments (Liu et al. 2017 §3.1): its own parts, or the shape-diameter-function
// segmentation of Shapira et al. 2008 (lib/geom/sdf_segment.h: SDF by OpenCL ray casting,
// GMM soft clustering, alpha-expansion graph cut, connected components) when it has none or
// when asked. docs/colorize.md "4. Mesh segments" has the parameters and the measured
// agreement with CGAL.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "cl/context.h"
#include "geom/sdf_segment.h"
#include "io/mesh.h"

namespace retex::colorize {

enum class Segmentation {
  automatic,  // the mesh's parts when it has more than one, else sdf
  parts,      // the mesh's own parts
  sdf,        // the shape-diameter segmentation
};
// "auto", "parts", "sdf".
const char* segmentationName(Segmentation s);
// The inverse; InvalidInput naming `subject` for anything else.
Segmentation parseSegmentation(const std::string& name, const std::string& subject = "segment");

struct MeshSegments {
  Segmentation used = Segmentation::parts;  // what was used: parts or sdf (automatic resolved)
  std::optional<io::Mesh> mesh;             // sdf: the mesh with the segments as its parts ("sdf_<i>")
  geom::SdfSegmentation sdf;                // sdf: the SDF, the mixture and the cut
  // summary.json's "sdf_segmentation" (sdf only): segments, mixture, energies, times.
  nlohmann::json summary() const;
};

// The mesh whose parts are the segments: `mesh` itself (parts), or out.mesh (sdf). `mode`
// automatic takes sdf when the mesh has a single part. InvalidInput "shape" without faces.
const io::Mesh& segmentMesh(cl::Context& ctx, const io::Mesh& mesh, Segmentation mode, const geom::SdfSegmentOptions& options,
                            MeshSegments& out);

}  // namespace retex::colorize
