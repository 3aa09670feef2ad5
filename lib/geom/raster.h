#pragma once
// The OpenCL rasterizer: per-pixel depth, face id, part id, barycentrics, normals and
// UVs of a triangle mesh seen by a pinhole or orthographic Camera.
//
// Rules (the kernel, kernels/geom/raster.cl, and its twin ref::rasterize share them):
//  - Every triangle is transformed to camera space (float32) and clipped against the
//    near plane z = near_plane (Sutherland-Hodgman, one plane, so a triangle becomes
//    0, 3 or 4 vertices), for both camera kinds. There is no far plane.
//  - A pixel is covered when its centre (x + 0.5, y + 0.5) lies inside the projected
//    (clipped) polygon. The edge test is cross(a - p, b - p), exactly antisymmetric
//    in floating point, so two triangles sharing an edge never both miss a pixel on it;
//    a centre exactly on an edge belongs to the polygon whose inward edge normal
//    points right, or straight down (the top-left rule in y-down pixel coordinates).
//    Polygons with zero projected area are skipped. No back-face culling.
//  - Depth = camera z where the pixel's ray meets the triangle's plane, clamped to the
//    clipped polygon's z range. The nearest depth wins; on an exact tie the smallest face id.
//  - Barycentrics (b1, b2) weigh corners 1 and 2 (corner 0: 1 - b1 - b2), perspective
//    correct (from the ray-plane hit in camera space), clamped into the triangle.
//    Corner i of face f is the i-th halfedge from tri.halfedge_handle(f) (next, next).
//  - Normals are in mesh (world) coordinates: `normal` interpolates the unit vertex
//    normals and renormalizes; `face_normal` is the unit cross(p1 - p0, p2 - p0) (by
//    winding, not flipped towards the camera).
//
// Device algorithm: (1) clear; (2) one work item per triangle loops over the pixels
// of its clipped bounding box and atomic_min's an order-preserving uint key of the
// depth; (3) the same loop again atomic_min's the face id where its key equals the
// stored one; (4) one work item per pixel computes the attributes of the winner.
// Where the device has 64-bit atomics (cl_khr_int64_extended_atomics, e.g. PoCL, most
// GPUs) steps 2-3 are one loop: atom_min of (depth key << 32 | face id), which picks the
// same winner, so the triangle loop runs once instead of twice (RasterOptions::int64_atomics;
// off by default: on the 2-core PoCL CPU it measured no faster, see bench/README.md).
// Cost: steps 2-3 are O(sum of triangle bounding-box areas) on one work item per
// triangle, so a mesh of a few huge triangles (e.g. a 12-triangle cube filling a 4096²
// image) serializes on a handful of work items; meshes of many small triangles spread
// well. A tiled/binned version is the known next step.
#include <vector>

#include <opencv2/core.hpp>

#include "cl/buffer.h"
#include "cl/device_image.h"
#include "geom/camera.h"
#include "io/mesh.h"

namespace retex::geom {

struct RasterOptions {
  float near_plane = 1e-4f;  // camera z below which geometry is clipped away (world units, > 0)
  bool attributes = true;    // false: only depth, face and part are computed (shadow maps, visibility)
  bool int64_atomics = false; // true: one 64-bit atomic z-buffer pass where the device has cl_khr_int64_extended_atomics (results are identical; no gain measured on PoCL CPU, so off by default)
  void check() const;        // throws InvalidArgument naming the field
};

// A mesh flattened to corners (3 per face, in face order), on the host.
struct MeshCorners {
  std::vector<float> positions;  // 9 floats per face: corner 0, 1, 2 (x, y, z), mesh coordinates
  std::vector<float> normals;    // 9 floats per face: the corners' unit vertex normals
  std::vector<float> uvs;        // 6 floats per face: the corners' halfedge texcoords (zeros without UVs)
  std::vector<int> parts;        // part id per face
  bool has_uvs = false;          // uvs came from the mesh (mesh.has_uvs)
  size_t faces() const { return parts.size(); }
};
// Which corner normals flattenCorners takes (crease_deg):
constexpr double kMeshNormals = -1;    // the mesh's corner normals (io/mesh.h: the file's, else split at mesh.crease_angle_deg)
constexpr double kVertexNormals = -2;  // each corner's vertex normal (the file's averaged per vertex, or OpenMesh's average over every face around it)
// crease_deg >= 0 splits the normals at that crease when the mesh has no file normals
// (mesh.has_normals false; file normals are kept), the rule of io::creaseNormals: 0 gives
// flat shading (face normals), 180 smooth. Vertices are never duplicated.
// Throws InvalidInput("mesh has no faces") for an empty mesh.
MeshCorners flattenCorners(const io::Mesh& mesh, double crease_deg = kMeshNormals);
// io::creaseNormals as corner normals (9 floats per face, faces in mesh order), crease_deg >= 0.
std::vector<float> creaseCornerNormals(const io::Mesh& mesh, double crease_deg);

// The mesh on the device, uploaded once for many renders (views, lights).
struct DeviceMesh {
  cl::Buffer positions, normals, uvs;  // float arrays as in MeshCorners
  cl::Buffer parts;                    // int per face
  int faces = 0;
  bool has_uvs = false;
  static DeviceMesh upload(cl::Context& ctx, const io::Mesh& mesh, double crease_deg = kMeshNormals);  // flattenCorners' rule
  static DeviceMesh upload(cl::Context& ctx, const MeshCorners& corners);
  cl::Context& context() const { return positions.context(); }
};

// Per-pixel results on the host. Where no triangle covers a pixel: depth +inf,
// face and part -1, every other value 0.
struct RasterMaps {
  cv::Mat depth;        // CV_32FC1: camera z
  cv::Mat face;         // CV_32SC1: face index
  cv::Mat part;         // CV_32SC1: part id of that face
  cv::Mat bary;         // CV_32FC2: (b1, b2)        (empty when !attributes)
  cv::Mat normal;       // CV_32FC3: interpolated unit normal (x, y, z), mesh coordinates (empty when !attributes)
  cv::Mat face_normal;  // CV_32FC3: unit face normal, mesh coordinates (empty when !attributes)
  cv::Mat uv;           // CV_32FC2: interpolated UV (empty when the mesh has no UVs or !attributes)
  // Pixels covered by some face.
  size_t coveredPixels() const;
};

// Per-pixel results on the device (same layout; face and part are int32 buffers).
struct DeviceRaster {
  int width = 0, height = 0;
  cl::DeviceImage depth;                     // 1 channel
  cl::Buffer face, part;                     // int32 per pixel
  cl::DeviceImage bary, normal, face_normal, uv;  // 2, 3, 3, 2 channels (empty when !attributes)
  bool has_uvs = false;
  RasterMaps download() const;
};

// Rasterizes `mesh` (already on the device) as seen by `camera` (camera.check() first).
DeviceRaster rasterize(const DeviceMesh& mesh, const Camera& camera, const RasterOptions& options = {});
// Convenience: upload, rasterize, download.
RasterMaps rasterize(cl::Context& ctx, const io::Mesh& mesh, const Camera& camera, const RasterOptions& options = {});

namespace ref {
// C++ twin: the same rules, triangle by triangle, row by row over each clipped bounding
// box, float32 with the same operation order as the kernel.
RasterMaps rasterize(const MeshCorners& corners, const Camera& camera, const RasterOptions& options = {});
RasterMaps rasterize(const io::Mesh& mesh, const Camera& camera, const RasterOptions& options = {});
}  // namespace ref

}  // namespace retex::geom
