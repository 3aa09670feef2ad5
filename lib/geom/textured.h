#pragma once
// Textured rendering for previews and turntables: the rasterizer's UV map looks up a
// texture atlas (bilinear), lit by a simple light or by a given shading image (e.g. one
// image of the shading basis, or skyShading of it).
//
// Rules (kernel kernels/geom/textured.cl and twin ref::renderTextured share them):
//  - UVs use the OBJ convention (v up) and the texture is an ordinary image (row 0 at the
//    top), as lib/io/export.h: texel coordinates are (u * W - 0.5, (1 - v) * H - 0.5), pixel
//    centres at integer + 0.5. Bilinear between the 4 nearest texels, clamped to the edge
//    (an atlas's charts are padded by the packer; nothing wraps).
//  - Shading: `none` = the texture as is; `light` = ambient + (1 - ambient) * max(0, dot(N, L))
//    with N the interpolated normal flipped towards the camera (as in shading.h) and L the
//    unit light_direction, or the direction to the camera (a headlight) when it is zero;
//    `image` = the given CV_32FC1 shading image (camera size) used as the factor.
//  - Output CV_32FC4 RGBA: rgb = texture rgb * factor, alpha = texture alpha (1 for RGB
//    textures) where the mesh covers the pixel; `background` elsewhere.
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "geom/raster.h"
#include "geom/views.h"
#include "io/mesh.h"

namespace retex::geom {

enum class TexturedShading { none, light, image };

struct TexturedOptions {
  TexturedShading shading = TexturedShading::light;  // how the texture is lit (see above)
  cv::Vec3f light_direction{0, 0, 0};  // world direction towards the light; zero = headlight (towards the camera)
  float ambient = 0.25f;               // `light`: the factor of surfaces facing away from the light, in [0, 1]
  cv::Mat shading_image;               // `image`: CV_32FC1 factor per pixel, camera size
  cv::Vec4f background{0, 0, 0, 0};    // RGBA of pixels the mesh does not cover
  void check() const;                  // throws InvalidArgument naming the field
};

// The texture as the kernel reads it: CV_32FC4 RGBA in [0,1] from 1, 3 or 4 channels of
// 8U / 16U / 32F (InvalidInput naming "texture" otherwise).
cv::Mat textureRgba(const cv::Mat& texture);

// Renders `mesh` (with UVs; InvalidInput "mesh has no UVs" otherwise) with `texture`.
cv::Mat renderTextured(cl::Context& ctx, const DeviceMesh& mesh, const Camera& camera, const cv::Mat& texture,
                       const TexturedOptions& options = {});
cv::Mat renderTextured(cl::Context& ctx, const io::Mesh& mesh, const Camera& camera, const cv::Mat& texture,
                       const TexturedOptions& options = {});

// `frames` cameras circling the mesh around `options.up` through its bounding-sphere centre,
// `elevation_degrees` above the horizontal plane, framed as viewCamera frames a view.
// Frame 0 looks from the side of +Z (projected off `up`), frames advance counter-clockwise about `up`.
std::vector<Camera> turntableCameras(const io::Mesh& mesh, int frames, double elevation_degrees = 20.0,
                                     const ViewOptions& options = {});

namespace ref {
// C++ twin: ref::rasterize, then the same float32 lookup and shading.
cv::Mat renderTextured(const MeshCorners& corners, const Camera& camera, const cv::Mat& texture,
                       const TexturedOptions& options = {});
cv::Mat renderTextured(const io::Mesh& mesh, const Camera& camera, const cv::Mat& texture,
                       const TexturedOptions& options = {});
}  // namespace ref

namespace detail {
void checkTexturedInputs(bool has_uvs, const Camera& camera, const cv::Mat& texture, const TexturedOptions& options);
}

}  // namespace retex::geom
