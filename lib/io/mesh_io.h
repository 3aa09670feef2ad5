#pragma once
// Mesh files <-> Mesh, by extension: .obj (the project's own parser), .ply
// (ascii, binary little/big endian; own reader/writer), .off.
//
// OBJ: v (x y z [w] or x y z r g b, colours ignored), vt, vn, f/fo with v, v/vt,
// v//vn, v/vt/vn and negative (relative) indices, polygons (fan-triangulated),
// comments, CRLF, `\` line continuation. Parts: `g name...` (several names are
// joined with a space); `o name` is used while no `g` follows it; faces before
// any group go to part "default". `usemtl` is recorded per part. Every number is
// parsed as a whole token and must be finite; bad numbers, bad indices and
// malformed statements throw InvalidInput naming "file:line".
//
// PLY: vertex x y z [nx ny nz] [u v | s t | texture_u texture_v | texture_s texture_t];
// face vertex_indices (or vertex_index) list, optional integer `part` property
// (any PLY integer type), optional per-corner `texcoord` list (2 floats per corner);
// part names from header lines `comment part <id> <name>` ("part<id>" when missing).
// Other elements and properties are skipped.
//
// OFF: [ST][C][N]OFF ascii, faces are polygons; colours ignored; one part.
//
// Every reader rejects a missing/empty/garbage file, NaN/inf coordinates, bad
// indices and truncated data with InvalidInput (subject = path, or path:line),
// and a mesh with no faces ("mesh has no faces"). Writers are atomic.
#include <filesystem>

#include "io/mesh.h"

namespace retex::io {

namespace fs = std::filesystem;

struct MeshReadOptions {
  bool drop_unused_vertices = true;  // leave out vertices that no face references
  bool split_non_manifold = true;    // duplicate vertices of non-manifold faces (false: such a file is InvalidInput)
  bool read_uvs = true;              // fill halfedge texcoords from the file's texture coordinates
  bool read_normals = true;          // use the file's normals (else they are computed from the faces)
  void check() const;                // throws InvalidArgument naming the field
  MeshBuildOptions buildOptions() const;
};

struct MeshWriteOptions {
  bool ply_binary = true;     // PLY payload: binary little-endian (false: ascii)
  bool write_uvs = true;      // write texture coordinates when the mesh has them
  bool write_normals = true;  // write vertex normals when the mesh has them (has_normals)
  void check() const;         // throws InvalidArgument naming the field
};

// Reads a mesh; the format comes from the extension (.obj, .ply, .off, any case).
// Unknown extension -> InvalidInput. See the file comment for what is accepted.
Mesh readMesh(const fs::path& path, const MeshReadOptions& options = {});

// Writes a mesh by extension (.obj with `g <part>` blocks and vt/vn; .ply with a
// `part` face property and `comment part` lines; .off geometry only), atomically.
// A mesh without faces -> InvalidArgument; unknown extension -> InvalidInput.
void writeMesh(const fs::path& path, const Mesh& mesh, const MeshWriteOptions& options = {});

// True for .obj / .ply / .off (any case).
bool isMeshExtension(const fs::path& path);

// Format-level entry points (used by readMesh / writeMesh; exposed for tests and tools).
MeshData parseObj(std::string_view text, const fs::path& subject);
MeshData parsePly(std::string_view bytes, const fs::path& subject);
MeshData parseOff(std::string_view text, const fs::path& subject);
std::string formatObj(const Mesh& mesh, const MeshWriteOptions& options);
std::string formatPly(const Mesh& mesh, const MeshWriteOptions& options);
std::string formatOff(const Mesh& mesh);

}  // namespace retex::io
