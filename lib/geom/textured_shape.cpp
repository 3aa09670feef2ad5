#include "geom/textured_shape.h"

#include <vector>

#include "geom/textured.h"
#include "geom/views.h"
#include "io/export.h"

namespace retex::geom {

void exportTexturedShape(const fs::path& dir, const io::Mesh& uv_mesh, const cv::Mat& atlas_image,
                         const cv::Vec3d& up) {
  std::vector<io::Material> materials = io::defaultMaterials(uv_mesh);
  for (auto& m : materials) m.texture = atlas_image;
  io::ExportOptions eo;
  eo.up = up;
  io::exportObj(dir / "shape.obj", uv_mesh, materials, eo);
  io::exportGlb(dir / "shape.glb", uv_mesh, materials, eo);
}

Camera reframedCamera(const Camera& reference, const io::Mesh& reference_mesh, const io::Mesh& mesh) {
  const BoundingSphere a = boundingSphere(reference_mesh), b = boundingSphere(mesh);
  const double s = b.radius / a.radius;
  Camera c = reference;
  const cv::Vec3d eye = b.center + (reference.center() - a.center) * s;
  c.t = -(c.R * eye);
  if (c.orthographic) {
    c.K(0, 0) /= s;
    c.K(1, 1) /= s;
  }
  return c;
}

Camera novelViewCamera(const io::Mesh& mesh, int width, int height, const cv::Vec3d& up) {
  ViewOptions vo;
  vo.width = width;
  vo.height = height;
  vo.up = up;
  return turntableCameras(mesh, 8, 20.0, vo)[3];
}

}  // namespace retex::geom
