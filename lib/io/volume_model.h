#pragma once
// The volumetric-illustration model file (Owada et al. 2004; docs/volume.md): a JSON file
// naming, per region, a closed surface mesh, its parent region (regions nest), a texture
// type, a reference image and rectangle, and its guidance. This is the file's syntax and
// everything that can be checked without opening the files it names;
// lib/pipelines/volume/model.h loads the meshes and images and checks the geometry.
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace retex::io {

enum class VolumeTexture { Isotropic, Layered, Oriented };
// "isotropic" / "layered" / "oriented"; anything else: InvalidInput naming `subject`.
VolumeTexture parseVolumeTexture(const std::string& name, const std::string& subject);
const char* volumeTextureName(VolumeTexture t);

// One bound of a layered region's 3D scalar field (value 0 for bound 0, 1 for bound 1).
struct VolumeBound {
  std::string surface;               // a region's name: that region's mesh surface is the bound ("" = `points`)
  std::string part;                  // with `surface`: only this part (OBJ group) of its mesh, a surface region
                                     // (the paper's Fig. 8 click on a region boundary); "" = the whole surface
  std::vector<cv::Vec3f> points;     // else a 3D polyline in model coordinates (a stroke drawn on a cross-section)
};

// A flow arrow of an oriented region.
struct VolumeArrow {
  cv::Vec3f at;   // position, model coordinates
  cv::Vec3f dir;  // direction (non-zero; normalized on use)
};

struct VolumeRegion {
  std::string name;                    // unique, non-empty
  std::string mesh;                    // closed surface mesh (OBJ / PLY / OFF), relative to the model file's folder
  std::string parent;                  // enclosing region's name ("" = top level); the mesh lies inside the parent's
  VolumeTexture type = VolumeTexture::Isotropic;  // texture type
  std::string image;                   // reference image, relative to the model file's folder
  cv::Rect rect;                       // reference rectangle in image pixels (width 0 = the whole image)
  // Layered: the two bound strokes on the reference image (pixels, >= 2 points each; the exemplar
  // is the image region between them, their end points joined by straight lines) and the two
  // 3D bounds the cut's control field interpolates between.
  std::vector<cv::Point2f> stroke0, stroke1;
  VolumeBound bound0, bound1;
  std::vector<VolumeArrow> arrows;     // oriented: flow arrows (>= 1)
  cv::Vec3f color{0.7f, 0.7f, 0.7f};   // surface colour in renders and exported meshes (RGB, [0, 1])
};

struct VolumeModel {
  std::vector<VolumeRegion> regions;   // >= 1; a parent before or after its children, no cycles
};

// Parses a model file's text. InvalidInput naming `subject` for bad JSON, a wrong "format" /
// "version", missing or wrongly typed fields, duplicate names, an unknown parent or bound
// surface, a parent cycle, non-finite numbers, a bad rectangle, short strokes, zero arrows.
VolumeModel parseVolumeModel(std::string_view text, const std::string& subject);
// The model as JSON text (parseVolumeModel reads it back to the same model).
std::string formatVolumeModel(const VolumeModel& model);

// Nesting depth of each region (0 = top level), in the order of model.regions.
std::vector<int> volumeRegionDepths(const VolumeModel& model);

}  // namespace retex::io
