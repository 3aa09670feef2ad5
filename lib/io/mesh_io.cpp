#include "io/mesh_io.h"

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "io/io_util.h"

namespace retex::io {

void MeshReadOptions::check() const {}

MeshBuildOptions MeshReadOptions::buildOptions() const {
  MeshBuildOptions b;
  b.drop_unused_vertices = drop_unused_vertices;
  b.split_non_manifold = split_non_manifold;
  b.use_uvs = read_uvs;
  b.use_normals = read_normals;
  return b;
}

void MeshWriteOptions::check() const {}

bool isMeshExtension(const fs::path& path) {
  const std::string ext = detail::lowerExtension(path);
  return ext == ".obj" || ext == ".ply" || ext == ".off";
}

Mesh readMesh(const fs::path& path, const MeshReadOptions& options) {
  options.check();
  detail::checkInputPath(path);
  const std::string ext = detail::lowerExtension(path);
  if (ext != ".obj" && ext != ".ply" && ext != ".off") {
    throw InvalidInput(fmt::format("unsupported mesh extension '{}' (use .obj, .ply or .off)",
                                   path.extension().string()),
                       path.string());
  }
  const std::string bytes = detail::readInputFile(path);
  MeshData data = ext == ".obj" ? parseObj(bytes, path) : ext == ".ply" ? parsePly(bytes, path)
                                                                        : parseOff(bytes, path);
  Mesh mesh = buildMesh(data, options.buildOptions(), path.string());
  log().debug("read mesh {}: {}", path.string(), mesh.stats.summary());
  if (mesh.stats.nonmanifold_faces_split) {
    log().warn("{}: {} non-manifold faces were split off (vertices duplicated)", path.string(),
               mesh.stats.nonmanifold_faces_split);
  }
  return mesh;
}

void writeMesh(const fs::path& path, const Mesh& mesh, const MeshWriteOptions& options) {
  options.check();
  if (mesh.faceCount() == 0) throw InvalidArgument("cannot write a mesh with no faces", path.string());
  const std::string ext = detail::lowerExtension(path);
  std::string bytes;
  if (ext == ".obj") {
    bytes = formatObj(mesh, options);
  } else if (ext == ".ply") {
    bytes = formatPly(mesh, options);
  } else if (ext == ".off") {
    bytes = formatOff(mesh);
  } else {
    throw InvalidInput(fmt::format("unsupported mesh extension '{}' (use .obj, .ply or .off)",
                                   path.extension().string()),
                       path.string());
  }
  writeFileAtomic(path, bytes);
}

}  // namespace retex::io
