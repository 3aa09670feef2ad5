#pragma once
// The project's mesh model: an OpenMesh triangle mesh plus a part label per face.
//
// Conventions every module relies on:
//  - Triangles only (polygons are fan-triangulated on load).
//  - Per-corner UVs live in the halfedge texcoords: for a face f and a halfedge h
//    of f, tri.texcoord2D(h) is the UV of tri.to_vertex_handle(h) in f. UVs use the
//    OBJ convention (origin bottom-left, v up).
//  - Normals are always present and unit length. Corner normals (the halfedge normals:
//    tri.normal(h) for the halfedge h pointing into the corner's vertex, in h's face) are
//    what renderers and exporters use: the file's own per-corner normals when
//    has_normals, else split at a crease angle (crease_angle_deg, default 30° like
//    Blender's auto smooth): a corner's normal is the corner-angle-weighted mean of the
//    face normals around its vertex reached without crossing a sharp edge (a boundary or
//    a dihedral angle above the crease), so a cube's faces are flat and a cylinder's sides
//    smooth, without duplicating vertices (meshes stay closed and manifold). Vertex
//    normals (tri.normal(v)) are the file's averaged per vertex, else OpenMesh's average
//    over every face around the vertex. Face normals are always computed.
//  - Part ids index part_names; every face has one.
// lib/geom builds algorithms on top of this; keep it a data type.
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

namespace retex::io {

struct MeshTraits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3f;
  using Normal = OpenMesh::Vec3f;
  using TexCoord2D = OpenMesh::Vec2f;
  VertexAttributes(OpenMesh::Attributes::Normal);
  FaceAttributes(OpenMesh::Attributes::Normal);
  HalfedgeAttributes(OpenMesh::Attributes::TexCoord2D | OpenMesh::Attributes::Normal |
                     OpenMesh::Attributes::PrevHalfedge);
};
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<MeshTraits>;

// The crease angle (degrees) at which corner normals are split when the file has none.
constexpr double kDefaultCreaseAngleDeg = 30.0;

// What building / loading a mesh did to the input.
struct MeshStats {
  size_t vertices_read = 0;            // vertex records in the input
  size_t faces_read = 0;               // face records (polygons) in the input
  size_t polygons_triangulated = 0;    // input faces with more than 3 corners, fan-triangulated
  size_t degenerate_faces_dropped = 0; // triangles with a repeated vertex (or polygons left with < 3 corners)
  size_t nonmanifold_faces_split = 0;  // faces OpenMesh rejected (complex edge/vertex), added on duplicated vertices
  size_t vertices_duplicated = 0;      // vertices created by those splits
  size_t unused_vertices_dropped = 0;  // input vertices no face referenced
  size_t corners_without_uv = 0;       // face corners with no UV in a mesh that has UVs (set to (0,0))
  // One line, e.g. "1200 vertices, 2400 faces read; 3 polygons triangulated; ...".
  std::string summary() const;
};

// A triangle mesh with named parts.
struct Mesh {
  TriMesh tri;                            // geometry; per-corner UVs in tri's halfedge texcoords
  OpenMesh::FPropHandleT<int> part;       // per-face part id, index into part_names (added by the constructor)
  std::vector<std::string> part_names;    // part names from OBJ g/o groups or PLY comments; at least one ("default")
  std::vector<std::string> part_materials;// OBJ `usemtl` of each part's first face ("" if none); same size as part_names
  bool has_uvs = false;                   // the halfedge texcoords came from the input
  bool has_normals = false;               // the corner normals came from the input (else split at crease_angle_deg)
  double crease_angle_deg = kDefaultCreaseAngleDeg;  // the crease the corner normals were split at (when !has_normals)
  MeshStats stats;                        // what loading did

  Mesh();
  // Copies re-bind `part` to the copied mesh's property (looked up by name).
  Mesh(const Mesh& other);
  Mesh& operator=(const Mesh& other);
  ~Mesh() = default;

  int partOf(TriMesh::FaceHandle f) const { return tri.property(part, f); }
  void setPart(TriMesh::FaceHandle f, int id) { tri.property(part, f) = id; }
  int partCount() const { return static_cast<int>(part_names.size()); }
  // Index of the part called `name`, or -1.
  int findPart(std::string_view name) const;
  // Appends a part (name must be non-empty) and returns its id.
  int addPart(std::string name, std::string material = {});
  size_t faceCount() const { return tri.n_faces(); }
  size_t vertexCount() const { return tri.n_vertices(); }
  // Number of faces per part (size partCount()).
  std::vector<size_t> partFaceCounts() const;
  // Axis-aligned bounds of the vertices (min, max); zero vectors for an empty mesh.
  std::pair<OpenMesh::Vec3f, OpenMesh::Vec3f> bounds() const;
  // The unit normal of the corner h points into (h's face, h's to-vertex).
  OpenMesh::Vec3f cornerNormal(TriMesh::HalfedgeHandle h) const { return tri.normal(h); }
  // Recomputes face normals and, unless has_normals, vertex normals and the corner normals
  // split at `crease_deg` ([0, 180]: 0 flat, 180 smooth; recorded in crease_angle_deg).
  void updateNormals(double crease_deg = kDefaultCreaseAngleDeg);

 private:
  void bindPartProperty();
};

// An indexed polygon soup: what readers produce and what buildMesh turns into a Mesh.
// Corners are stored flat; face f owns corners [face_start[f], face_start[f+1]).
struct MeshData {
  std::vector<OpenMesh::Vec3f> positions;  // vertex positions (must be finite)
  std::vector<OpenMesh::Vec3f> normals;    // normal pool referenced by corner_normal
  std::vector<OpenMesh::Vec2f> uvs;        // UV pool referenced by corner_uv
  std::vector<size_t> face_start{0};       // CSR offsets into the corner arrays, size faces+1
  std::vector<int> corner_vertex;          // vertex index of each corner
  std::vector<int> corner_uv;              // UV index of each corner, -1 = none (may be empty: no UVs)
  std::vector<int> corner_normal;          // normal index of each corner, -1 = none (may be empty: no normals)
  std::vector<int> face_part;              // part id of each face (may be empty: all part 0)
  std::vector<std::string> part_names;     // names for the part ids (empty: {"default"})
  std::vector<std::string> part_materials; // optional, same size as part_names

  size_t faceCount() const { return face_start.size() - 1; }
  // Appends a face; uv/normal index lists are empty or one per corner.
  void addFace(const std::vector<int>& vertices, int part_id = 0, const std::vector<int>& uv_indices = {},
               const std::vector<int>& normal_indices = {});
};

struct MeshBuildOptions {
  bool drop_unused_vertices = true;  // leave out vertices no face references
  bool split_non_manifold = true;    // duplicate the vertices of faces OpenMesh rejects (false: InvalidInput)
  bool use_uvs = true;               // copy the corners' UVs into the halfedge texcoords
  bool use_normals = true;           // use the input normals (unit corner normals averaged per vertex) instead of computing them
  void check() const;                // throws InvalidArgument naming the field (all values valid today)
};

// Turns `data` into a Mesh: fan-triangulates, drops degenerate triangles, splits
// non-manifold faces (see MeshStats), fills UVs / normals, computes face normals.
// `subject` (usually the file path) names the input in errors. Throws
// InvalidInput for out-of-range indices, non-finite positions, a part id outside
// part_names, and "mesh has no faces" when nothing is left.
Mesh buildMesh(const MeshData& data, const MeshBuildOptions& options, const std::string& subject);

// Corner normals split at `crease_deg` (>= 0; 180 and above: smooth everywhere) from the
// current face normals, indexed by halfedge index (boundary halfedges: zero), the rule of
// the conventions above. Throws InvalidArgument for a negative or non-finite angle.
std::vector<OpenMesh::Vec3f> creaseNormals(const Mesh& mesh, double crease_deg);

// True when every vertex is manifold (one fan) and no face was split off at load.
bool isManifold(const Mesh& mesh);
// Human-readable description of the non-manifold parts ("" when manifold).
std::string manifoldReport(const Mesh& mesh);
// Throws InvalidInput(manifoldReport) naming `subject` unless isManifold(mesh).
void requireManifold(const Mesh& mesh, const std::string& subject);

}  // namespace retex::io
