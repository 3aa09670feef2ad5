#pragma once
// View estimation and shape retrieval by HOG distance: the camera of a photo for a given
// shape S, and the most similar shape of a collection (Wang et al. 2016, §4 and Fig. 4, the
// transfer's first stage; Liu et al. 2017 §2.1 for colorization).
//
// Distance (a HOG search in the manner of Liu et al. 2017 §2.1, the acceptable default the
// issue names in place of the paper's external pose estimator):
//  - the photo's object mask and the render's coverage are each cropped to their bounding
//    box, grown by `crop_margin` to a square and resampled to hog_size² (so the distance
//    ignores the object's position and size in the frame);
//  - two images per side: the silhouette (mask) and an edge image (Canny of the photo's
//    luminance inside the mask / Canny of the render's normal shading, plus the
//    silhouette's outline on both sides), each Gaussian-blurred by blur_sigma;
//  - cv::HOGDescriptor (16² blocks, 8² stride and cells, 9 bins) of each;
//  - D = |HOG(sil_photo) - HOG(sil_render)| + edge_weight * |HOG(edge_photo) - HOG(edge_render)|.
//
// estimateView renders S from the 60 standard views (geom/views.h, `up` shown up), refines
// the `refine_top` best by coordinate descent over small camera rotations about the
// bounding-sphere centre (pitch, yaw, roll; the step halves each round), then fits the
// camera to the photo: distance and lateral offset from the mask's bounding box, followed
// by a local search over scale and translation that maximizes the silhouette IoU.
// The focal length is not estimated: the photo camera gets fov_degrees across its smaller side.
#include <filesystem>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "io/mesh.h"

namespace retex::vision {

namespace fs = std::filesystem;

// Which image pair the HOG distance compares (issue 23 item 2; measured in docs/colorize.md):
//  - silhouette_edges: blurred silhouettes + edge images (above), the transfer's measure;
//  - lambert: Liu et al. 2017 §2.1, Eq. 1: the photo's luminance inside the mask against the
//    render's Lambert shading under a headlight (|n . v|, ambient 0.15), each cropped and
//    blurred as above; D = |HOG(gray_photo) - HOG(lambert_render)| (edge_weight unused).
//  - lambert_edges: both cues, D = |HOG(gray_photo) - HOG(lambert_render)| + edge_weight *
//    |HOG(edge_photo) - HOG(edge_render)| with the edge images of silhouette_edges (the
//    photo's interior edges tell a front from a back where the silhouette and the headlight
//    shading are symmetric; measured in docs/colorize.md).
enum class ViewDescriptor { silhouette_edges, lambert, lambert_edges };

struct ViewEstimationOptions {
  ViewDescriptor descriptor = ViewDescriptor::silhouette_edges;  // the image pair HOG compares (see above)
  int hog_size = 96;                 // side (px) of the square silhouette / edge images fed to HOG (multiple of 8, >= 32)
  double crop_margin = 0.08;         // bounding box grown by this fraction of its larger side before resampling (>= 0)
  double blur_sigma = 1.5;           // Gaussian blur (px at hog_size) of silhouette and edge images before HOG (>= 0)
  double edge_weight = 0.5;          // weight of the edge HOG distance against the silhouette HOG distance (>= 0)
  int render_size = 192;             // side (px) of the square renders used in the view search (>= 32)
  double fov_degrees = 30.0;         // field of view assumed for the photo and the search views (across the smaller side), (0, 170)
  cv::Vec3d up{0, 0, 1};             // mesh direction shown up in the photo (retex's furniture meshes are Z-up), non-zero
  int refine_top = 3;                // standard views refined (the best by distance), >= 1
  int refine_rounds = 4;             // rotation refinement rounds (0 = keep the standard view), >= 0
  double refine_step_degrees = 8.0;  // first rotation step of the refinement (halved every round), > 0
  int fit_rounds = 3;                // scale / translation IoU search rounds at the photo's size (0 = bounding box fit only), >= 0
  void check() const;                // throws InvalidArgument naming the field
};

// HOG descriptors of one silhouette (+ edges), ready for distances.
struct ShapeDescriptor {
  std::vector<float> silhouette;  // HOG of the blurred normalized silhouette
  std::vector<float> edges;       // HOG of the blurred normalized edge image
};

// Descriptor of the photo: `mask` CV_8UC1 (non-zero = object); `photo` CV_32FC3 RGB in
// [0, 1] of the same size, or empty (silhouette outline only as edges). InvalidInput
// ("mask is empty", subject "mask") when no pixel is set.
ShapeDescriptor describePhoto(const cv::Mat& mask, const cv::Mat& photo, const ViewEstimationOptions& options);
// Descriptor of a render: `coverage` CV_8UC1, `normal` CV_32FC3 (mesh coordinates, as the
// rasterizer gives) and the camera that produced them (for the shading direction).
ShapeDescriptor describeRender(const cv::Mat& coverage, const cv::Mat& normal, const geom::Camera& camera,
                               const ViewEstimationOptions& options);
double descriptorDistance(const ShapeDescriptor& a, const ShapeDescriptor& b, const ViewEstimationOptions& options);

struct ViewEstimate {
  geom::Camera camera;                 // the photo's camera (photo size, fov_degrees)
  int view_index = -1;                 // standard view (0-59) the refined camera started from
  double distance = 0;                 // HOG distance of the refined camera
  double view_distance = 0;            // HOG distance of that standard view before refinement
  double rotation_from_view_degrees = 0; // how far the refinement rotated away from the standard view
  double silhouette_iou = 0;           // IoU of the final camera's coverage with the photo mask
  std::vector<double> view_distances;  // HOG distance of each of the 60 standard views
};

// Camera of the photo for mesh S. `mask` CV_8UC1, `photo` CV_32FC3 or empty (same size).
ViewEstimate estimateView(cl::Context& ctx, const io::Mesh& mesh, const cv::Mat& mask, const cv::Mat& photo,
                          const ViewEstimationOptions& options = {});

// Rotation angle (degrees) between two cameras' orientations: angle of R_a R_b^T.
double rotationErrorDegrees(const geom::Camera& a, const geom::Camera& b);
// IoU of two CV_8UC1 masks of the same size (0 when both are empty).
double maskIou(const cv::Mat& a, const cv::Mat& b);

struct RetrievalResult {
  std::vector<fs::path> meshes;    // the candidates, in the order given (folder: sorted by name)
  std::vector<double> distances;   // min over the 60 views of the HOG distance, per mesh
  std::vector<int> best_views;     // the view achieving it, per mesh
  int best = -1;                   // index of the most similar mesh
};

// Shape retrieval (Wang §4, Fig. 4): the mesh whose best standard view is closest to the
// photo. Meshes that fail to load throw InvalidInput naming the file.
RetrievalResult retrieveShape(cl::Context& ctx, const std::vector<fs::path>& meshes, const cv::Mat& mask,
                              const cv::Mat& photo, const ViewEstimationOptions& options = {});
// Every .obj / .ply / .off file of `folder`, sorted. InvalidInput (subject = the folder)
// when it is missing or holds no mesh.
std::vector<fs::path> collectionMeshes(const fs::path& folder);
// retrieveShape over collectionMeshes(folder).
RetrievalResult retrieveShapeFromFolder(cl::Context& ctx, const fs::path& folder, const cv::Mat& mask,
                                        const cv::Mat& photo, const ViewEstimationOptions& options = {});

}  // namespace retex::vision
