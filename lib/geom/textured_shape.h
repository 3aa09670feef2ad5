#pragma once
// A textured shape's outputs, shared by every pipeline that writes one (transfer,
// propagate, the demo): the OBJ+MTL+PNG and glTF-binary export of a mesh with UVs and one
// atlas, and the cameras its preview renders use.
#include <filesystem>

#include <opencv2/core.hpp>

#include "geom/camera.h"
#include "io/mesh.h"

namespace retex::geom {

namespace fs = std::filesystem;

// Writes dir/shape.obj (+ shape.mtl and the atlas PNG per part material; the mesh's frame) and
// dir/shape.glb (turned so that `up`, the mesh's up, is glTF's +Y).
void exportTexturedShape(const fs::path& dir, const io::Mesh& uv_mesh, const cv::Mat& atlas_image,
                         const cv::Vec3d& up);

// A camera for `mesh` that sees it from the side `reference` saw `reference_mesh` from:
// the same intrinsics and orientation, the eye at the same direction from the bounding-
// sphere centre and at a distance scaled by the two radii (so the mesh fills the frame as
// the reference did).
Camera reframedCamera(const Camera& reference, const io::Mesh& reference_mesh, const io::Mesh& mesh);

// The novel view the textured outputs render: turntable frame 3 of 8, 20° above the
// horizontal, around `up`, at width x height.
Camera novelViewCamera(const io::Mesh& mesh, int width, int height, const cv::Vec3d& up);

}  // namespace retex::geom
