#pragma once
// Per-part UV charts with preserved texel scale and aligned orientation (Wang et al. 2016
// §4.4, §5), on the host (Eigen; no OpenCL: every step is sparse, sequential per chart).
//
// Stages, each timed in UvAtlas::timings_ms:
//  1. segment:  each part is split into charts by normal deviation (as Blender's Smart UV
//               Project's angle limit): a chart grows from its seed face (the largest
//               unassigned face) over edge-adjacent faces of the same part, flattest first,
//               while a face's normal stays within angle_limit_deg of both the seed normal
//               and the chart's area-weighted mean normal. Adjacency is by welded vertex
//               positions (meshes split at load as non-manifold stay connected); an edge
//               shared by more than two faces is a chart boundary. Winding is made
//               consistent inside a chart while it grows (a neighbour that traverses the
//               shared edge in the same direction is flipped), so inconsistent winding
//               neither breaks charts nor flips UV triangles.
//  2. parameterize: the chart is projected onto the plane of its mean normal (no triangle
//               flips: every oriented face normal is within the angle limit < 90° of it),
//               LSCM (Levy et al. 2002) with the projection's two extreme vertices pinned
//               starts from there (the projection is kept where LSCM flips a triangle), then
//               ARAP (Liu et al. 2008, local/global with cotangent weights, SimplicialLDLT
//               factored once per chart) refines it. ARAP keeps lengths, hence the
//               texel scale. A chart whose result has a flipped triangle, overlaps itself
//               (texel centres covered twice at the final texel scale; charts over 16M
//               texels skip this check), or exceeds the distortion bounds first tries ARAP
//               from the other start, then the bare projection, and is otherwise cut in two
//               across its longer projected axis (connected pieces re-parameterized,
//               recursively; one triangle always fits).
//  3. scale:    each chart is scaled so its UV area equals its 3D area × texels_per_unit²
//               (texel units).
//  4. orient:   per face, `up` is projected into the face plane and mapped through the
//               face's 3D→UV Jacobian; on faces whose normal is within up_fallback_deg of
//               ±up (up projects to ~0) `forward` is used instead. Area-weighted RANSAC
//               over those directions (inlier threshold ransac_inlier_deg), refined by the
//               inliers' area-weighted circular mean, gives the chart's rotation that maps
//               them to +v. Every chart of a part is rotated by its own RANSAC (the paper has
//               one chart per part; with several, each is aligned the same way). With
//               part_rotation_deg[part] = α (part_forward_rotation_deg for faces that use
//               forward) each face's direction votes for +v lying α counter-clockwise from it
//               (a texture whose pattern is rotated against the object's up).
//  5. pack:     bounding rectangles (axis-aligned after the rotation, which must not change
//               again) sorted by height, skyline bottom-left packing, `margin` texels
//               between charts and to the atlas border; the atlas width is chosen near
//               sqrt(total area) and widened until the atlas is about square.
//
// Convention: a chart texel (x, y) with y up maps to UV (x / width, y / height) (OBJ
// convention, v up, origin bottom-left), so a texture image of width × height pixels has
// texels_per_unit pixels per unit of surface length everywhere (up to the distortion).
// UVs are written per corner into the mesh's halfedge texcoords (io/mesh.h).
//
// Defined behaviours: a degenerate face (area below degenerate_area × bbox diagonal², or a
// repeated welded vertex) gets all three corners at one UV point (a vertex it shares with a
// chart, else the atlas origin) and is counted; a part without faces has no charts and is
// listed in empty_parts; a mesh with no faces or non-finite positions is InvalidInput.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "io/mesh.h"

namespace retex::geom {

struct UvChartOptions {
  double texels_per_unit = 0;        // texels per unit surface length (> 0), or 0: chosen so the atlas's longer side is within [0.9, 1.05] x auto_atlas_size (charts rescaled after packing, up to 8 tries)
  int auto_atlas_size = 1024;        // target atlas side for texels_per_unit = 0 (16..16384)
  cv::Vec3d up{0, 1, 0};             // 3D up direction mapped to +v (finite, non-zero)
  cv::Vec3d forward{0, 0, 0};        // used instead of up on faces nearly perpendicular to up (finite, not parallel to up); 0 = +z, or -y when up is within 10° of ±z
  cv::Vec3d forwardDirection() const;  // forward, or the automatic choice when it is 0
  std::vector<double> part_rotation_deg; // optional, per part id: +v lies this angle (degrees) counter-clockwise (seen from the
                                         // side the faces' winding points to) from the mapped up, e.g. a material group's texture rotation; missing = 0
  std::vector<double> part_forward_rotation_deg; // the same for faces that map `forward` (nearly perpendicular to up)
  std::vector<char> part_mirror;     // optional, per part id: nonzero mirrors the part's charts (u -> -u after the rotation), so a
                                     // part wound inward shows the texture unmirrored seen from outside; its rotations above are then
                                     // meant as seen from the side opposite the winding; missing = 0
  double angle_limit_deg = 66;       // chart growth: max angle between a face normal and the chart's seed / mean normal (1..89)
  double up_fallback_deg = 15;       // faces whose normal is within this angle of ±up use forward (0..60)
  double ransac_inlier_deg = 20;     // RANSAC inlier threshold on the per-face rotation angles (0..90]
  int ransac_iterations = 64;        // RANSAC hypotheses per chart (>= 1)
  enum class Init { projection, lscm };
  Init init = Init::lscm;            // ARAP start: LSCM (conformal, two pinned vertices; the projection where LSCM flips) or the planar projection (flip-free)
  int arap_iterations = 12;          // ARAP local/global iterations (0 = keep the initialization)
  double max_angle_distortion = 0.25;// split a chart whose area-weighted mean |log(s1/s2)| exceeds this (> 0)
  double max_area_distortion = 0.25; // split a chart whose area-weighted mean |log(s1 s2)| (before its global rescale) exceeds this (> 0)
  bool check_overlap = true;         // split charts whose UV triangles overlap each other (rasterized at texel scale)
  int margin = 2;                    // empty texels between charts and to the atlas border (0..64)
  int max_atlas_size = 16384;        // largest allowed atlas side in texels (InvalidArgument "texels_per_unit" beyond)
  double degenerate_area = 1e-12;    // faces below this × bbox diagonal² are degenerate (>= 0)
  std::uint64_t seed = 0;            // RANSAC sampling seed
  void check() const;                // throws InvalidArgument naming the field
};

// One chart's place and quality. Distortions use the singular values s1 >= s2 of each
// face's Jacobian from 3D length to UV texels / texels_per_unit (so 1 is exact), area-weighted.
struct UvChart {
  int part = 0;                      // part id
  int faces = 0;                     // faces in the chart (non-degenerate)
  double area_3d = 0;                // surface area (mesh units²)
  double area_uv = 0;                // UV area in texels²
  double angle_distortion = 0;       // mean |log(s1 / s2)| (0 = conformal)
  double angle_distortion_max = 0;   // max over faces
  double area_distortion = 0;        // mean |log(s1 s2)| after the chart's rescale (0 = area-preserving)
  double area_distortion_max = 0;    // max over faces
  double stretch_max = 1;            // max over faces of max(s1, 1/s2)
  int flipped = 0;                   // faces with a negative Jacobian determinant (before part_mirror)
  bool mirrored = false;             // part_mirror applied
  double rotation_deg = 0;           // rotation applied by the orientation step
  double up_error_deg = 0;           // area-weighted mean angle between the mapped up (or forward) and +v, over the RANSAC inliers
  double inlier_area_fraction = 0;   // area fraction of the faces within ransac_inlier_deg after rotation
  int splits = 0;                    // how many times the chart's faces were cut before it was accepted
  int x = 0, y = 0, width = 0, height = 0;  // texel rectangle in the atlas (y up), excluding the margin
};

struct UvAtlas {
  int width = 0, height = 0;         // atlas size in texels (the texture image size)
  double texels_per_unit = 0;        // the scale used (chosen when the option was 0)
  double fill = 0;                   // UV area / atlas area
  std::vector<UvChart> charts;       // in part order; within a part in segmentation order (largest seed first)
  std::vector<int> face_chart;       // chart of each face, -1 for a degenerate face
  std::vector<signed char> face_orientation;  // +1: the face's winding agrees with its chart, -1: the chart reversed it (inconsistent winding), 0: degenerate
  size_t degenerate_faces = 0;       // faces that got a single-point UV
  std::vector<int> empty_parts;      // parts without faces
  std::map<std::string, double> timings_ms;  // per stage: segment, parameterize, orient, pack, write
  // Area-weighted means over all charts.
  double meanAngleDistortion() const;
  double meanAreaDistortion() const;
  int flippedFaces() const;
};

// Charts, parameterizes, orients and packs every part, writes the per-corner UVs into
// mesh.tri's halfedge texcoords and sets mesh.has_uvs. Throws InvalidInput (subject "mesh")
// for an empty mesh or non-finite positions, InvalidArgument("texels_per_unit") when the
// atlas would exceed max_atlas_size.
UvAtlas computeUvCharts(io::Mesh& mesh, const UvChartOptions& options = {});

// Per-face distortion of the mesh's current UVs against texels_per_unit * (atlas width,
// height): singular values (s1 >= s2) of the Jacobian 3D length -> texels / texels_per_unit,
// and the sign of its determinant. Degenerate faces give {0, 0, 0}.
struct FaceDistortion {
  double s1 = 0, s2 = 0;  // singular values
  int sign = 0;           // +1 counter-clockwise in UV for the face's own winding, -1 clockwise, 0 degenerate
};
// A face is flipped in its chart when sign * atlas.face_orientation[f] < 0.
std::vector<FaceDistortion> faceDistortions(const io::Mesh& mesh, int atlas_width, int atlas_height,
                                            double texels_per_unit);

// A colour image of the UV layout: one flat tint per chart, the margin background dark,
// triangle edges drawn thin; longest side at most max_side pixels (row 0 = top = v 1).
// RGB CV_32FC3 in [0, 1].
cv::Mat uvLayoutImage(const io::Mesh& mesh, const UvAtlas& atlas, int max_side = 1024);

}  // namespace retex::geom
