#pragma once
// A volumetric-illustration model loaded (Owada et al. 2004; the file: lib/io/volume_model.h,
// docs/volume.md): each region's closed surface and reference image, the model's unit-box
// frame, and the geometric checks the file syntax cannot make.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "geom/cut.h"
#include "geom/mesh_ops.h"
#include "io/mesh.h"
#include "io/volume_model.h"

namespace retex::volume {

namespace fs = std::filesystem;

struct LoadedRegion {
  io::Mesh mesh;                              // the region's closed surface, in unit-box coordinates
  cv::Mat image;                              // reference image, CV_32FC3 RGB in [0, 1]
  cv::Rect rect;                              // reference rectangle (the whole image when the file gives none)
  std::unique_ptr<geom::MeshInside> inside;   // point-in-mesh test of `mesh`
  int depth = 0;                              // nesting depth (0 = top level)
};

struct VolumeModelData {
  io::VolumeModel spec;                 // the file as parsed
  fs::path file;                        // where it was read from
  geom::Similarity to_unit;             // model coordinates -> unit box (centred, longest side 1)
  std::vector<LoadedRegion> regions;    // same order as spec.regions
  int findRegion(const std::string& name) const;  // index or -1
};

// Reads and checks a model file: the JSON (io::parseVolumeModel), every mesh (readable,
// closed: no boundary edges, manifold) and image (readable, rectangle and strokes inside
// it), and the nesting (every vertex of a region's mesh inside its parent's). InvalidInput
// naming the model file (or the mesh / image file that cannot be read).
VolumeModelData loadVolumeModel(const fs::path& file);
// The same from a parsed model (an edited one: `retex volume serve`); the files it names are
// relative to file's folder, errors name `file`.
VolumeModelData loadVolumeModel(const io::VolumeModel& spec, const fs::path& file);

// Writes the model file (io::formatVolumeModel) atomically after checking that it parses.
void saveVolumeModel(const fs::path& file, const io::VolumeModel& model);

}  // namespace retex::volume
