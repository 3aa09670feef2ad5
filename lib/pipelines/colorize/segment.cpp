#include "pipelines/colorize/segment.h"

#include "core/error.h"

namespace retex::colorize {

const char* segmentationName(Segmentation s) {
  switch (s) {
    case Segmentation::automatic: return "auto";
    case Segmentation::parts: return "parts";
    case Segmentation::sdf: return "sdf";
  }
  return "?";
}

Segmentation parseSegmentation(const std::string& name, const std::string& subject) {
  if (name == "auto") return Segmentation::automatic;
  if (name == "parts") return Segmentation::parts;
  if (name == "sdf") return Segmentation::sdf;
  throw InvalidInput(fmt::format("unknown segmentation '{}' (auto, parts or sdf)", name), subject);
}

nlohmann::json MeshSegments::summary() const {
  const geom::SdfSegmentation& s = sdf;
  return {{"segments", s.segments},
          {"clusters", s.mixture.mean.size()},
          {"cluster_means", s.mixture.mean},
          {"cluster_sigmas", s.mixture.sigma},
          {"cluster_weights", s.mixture.weight},
          {"em_iterations", s.mixture.iterations},
          {"energy_initial", s.energy_initial},
          {"energy_final", s.energy_final},
          {"sweeps", s.sweeps},
          {"rays", s.sdf.rays_cast},
          {"missing_faces", s.sdf.missing},
          {"sdf_min", s.sdf.value_min},
          {"sdf_max", s.sdf.value_max},
          {"sdf_ms", s.sdf_ms},
          {"cast_ms", s.sdf.cast_ms},
          {"cluster_ms", s.cluster_ms},
          {"cut_ms", s.cut_ms}};
}

const io::Mesh& segmentMesh(cl::Context& ctx, const io::Mesh& mesh, Segmentation mode, const geom::SdfSegmentOptions& o,
                            MeshSegments& out) {
  RETEX_CHECK_INPUT(mesh.faceCount() > 0, "shape", "the shape has no faces");
  out = MeshSegments{};
  out.used = mode == Segmentation::automatic ? (mesh.partCount() > 1 ? Segmentation::parts : Segmentation::sdf) : mode;
  if (out.used == Segmentation::parts) return mesh;
  out.sdf = geom::segmentBySdf(ctx, mesh, o);
  out.mesh = geom::meshWithSegments(mesh, out.sdf.segment, out.sdf.segments);
  return *out.mesh;
}

}  // namespace retex::colorize
