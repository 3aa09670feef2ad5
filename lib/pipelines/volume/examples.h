#pragma once
// Generated example models (closed meshes + procedural reference images + model.json) for
// the demo, the tests and docs/examples/volume: nothing read from outside.
//  * "fruit": skin (isotropic, dark red mottled), flesh (isotropic, pale speckled), core
//    (isotropic, seeds) — three nested ellipsoids.
//  * "log": bark (isotropic) around wood (layered: growth rings from the pith surface, bound 0,
//    to the wood surface, bound 1) around a thin pith (isotropic).
//  * "muscle": a fascia (isotropic) around fibres (oriented: flow arrows along the long axis,
//    converging at the ends; the reference image is the fibres' cross-section).
#include <cstdint>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

#include "io/mesh.h"

namespace retex::volume {

namespace fs = std::filesystem;

// A closed UV ellipsoid (stacks x slices quads, poles as fans), outward normals.
io::Mesh ellipsoidMesh(const cv::Vec3d& centre, const cv::Vec3d& radii, int stacks = 16, int slices = 24);
// A closed cylinder along +Y (caps as fans around a centre vertex).
io::Mesh cylinderMesh(double radius, double y0, double y1, int slices = 32);

// Writes example `name` ("fruit", "log", "muscle") into `dir` (created): model.json, the meshes (OBJ)
// and the images (PNG), `side` pixels per reference image side (64..1024). InvalidArgument for
// an unknown name. Returns the model file's path.
fs::path writeExampleModel(const std::string& name, const fs::path& dir, int side = 128, std::uint64_t seed = 1);

}  // namespace retex::volume
