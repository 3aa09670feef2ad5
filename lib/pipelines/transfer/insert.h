#pragma once
// Object insertion with the estimated illumination (Wang et al. 2016 §7.1): a new object E
// is placed on the retrieved shape S in the photo and lit by the lights the transfer
// estimated, so that it casts its shadow onto the photo and is shaded and shadowed like it.
//
// Method (docs/transfer.md, "Object insertion (§7.1)"):
//  1. Placement: the ray of the photo pixel `at` meets S (its depth from the camera); E is
//     turned by `rotate_deg` about the transfer's up u, scaled by `scale` about its own
//     bounding-box centre, and moved so that its lowest point along u sits on the hit point
//     (E's horizontal centre on the ray's hit, its minimum u-coordinate at the hit's).
//  2. Three renders with the transfer's basis settings (BasisSettings: lights, distance,
//     shadows, shadow-map size, AO, normals) and S's own light rig (the point lights where
//     the transfer placed them, around S's box), every shadow map framing S ∪ E; only lights
//     with a non-zero coefficient are rendered (geom::ShadingScene):
//       I_S   = Σ_k c_k B_k(S)                  S alone;
//       I_S*  = Σ_k c_k B_k(S | E casts only)   S with E present but unseen by the camera;
//       I_E   = Σ_k c_k B_k(E | S casts only)   E, shadowed (and occluded, with AO) by S;
//     per channel (c_k = the R, G, B coefficients, by default averaged over the channels:
//     grey_lights), plus `ambient` (× the AO factor when the basis has AO). In I_E the basis
//     lights below the support plane through the hit are not shadowed by S (below_support).
//  3. The photo in linear light (sRGB decoded), multiplied by C = I_S* / I_S where I_S >=
//     min_shading (else C = 1), so E's shadow and occlusion darken S as the lights would;
//     then E's colour, albedo × I_E × exposure (albedo: the texture through E's UVs, sRGB
//     decoded, or `color`), composited over it with E's coverage (× the texture's alpha)
//     where E is in front of S (S occludes E); back to sRGB. (C is capped at 1: adding E
//     only takes light away; the renderer has no interreflection.)
//  4. Exposure (basis lights only): the estimate fixes the shading only up to one factor g
//     (photo = R · S = (R / g) · (g S)), so E's colour albedo × I_E is on the photo's
//     exposure only once g is chosen. The white-patch rule: over S's lit, unclipped pixels
//     (I_S >= 0.1 × its 99th percentile in every channel, every sRGB channel below 0.98, the
//     photo's alpha >= 0.99), r(p) = max_c photo_c(p) / I_S,c(p) (linear) = ρ(p) g with ρ
//     S's true reflectance; g = the white_percentile-th percentile of r / white_reflectance
//     (S's brightest reflectance is white_reflectance). One factor for the
//     three channels (the estimate's lights are white by construction: Σ_k c_k = 1 in each).
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "io/mesh.h"
#include "pipelines/transfer/illumination.h"

namespace retex::transfer {

namespace fs = std::filesystem;

// The light an insertion renders with: a set of basis lights (with the transfer's settings)
// or explicit point lights (e.g. a scene's true lights), each with an RGB intensity.
struct InsertLights {
  std::array<std::vector<double>, 3> coefficients;  // basis lights: c_k per channel, K = settings.shading.lights entries each
  std::vector<cv::Vec3f> positions;                 // explicit point lights (world); when given, `rgb` holds their intensities and `coefficients` is unused
  std::vector<cv::Vec3f> rgb;                       // intensity of each explicit point light (linear RGB, >= 0)
};

// What a transfer output folder gives the insertion.
struct InsertSource {
  fs::path dir;
  io::Mesh shape;          // DIR/shape.obj (S)
  geom::Camera camera;     // DIR/camera.json
  BasisSettings basis;     // DIR/illumination.json "basis"
  InsertLights lights;     // DIR/illumination.json "coefficients" (R, G, B)
};

// Reads shape.obj, camera.json and illumination.json of a transfer output. InvalidInput
// (subject "from") for a missing folder or file, a corrupt one, an illumination.json
// without the basis record (older outputs) or with coefficients that do not fit it.
InsertSource loadInsertSource(const fs::path& dir);

// Reads explicit point lights: {"lights": [{"position": [x,y,z], "rgb": [r,g,b]}, ...]}
// (or "watts": P instead of "rgb": intensity P / (4 π² d²) for all channels, d = the
// distance to `center`: a Lambertian surface of albedo ρ at distance d facing a Cycles point
// light of P watts has radiance ρ P cos θ / (4 π² d²)). InvalidInput naming `subject`.
InsertLights readPointLights(const nlohmann::json& j, const cv::Vec3d& center, const std::string& subject);

struct InsertOptions {
  cv::Point2d at{-1, -1};         // photo pixel (column, row; pixel (i, j) covers [i, i+1) x [j, j+1)) where E stands
  double scale = 1;               // uniform scale of E about its bounding-box centre (> 0)
  double rotate_deg = 0;          // turn of E about the up direction (degrees, counter-clockwise seen from above)
  double min_shading = 1e-3;      // the ratio's guard: C = 1 where I_S is below this (linear, > 0)
  cv::Vec3f ambient{0, 0, 0};     // uniform light added to every shading (linear RGB, >= 0; × AO with an AO basis)
  double exposure = 1;            // factor of E's rendered colour (> 0), times the auto exposure below
  // How E's colour is put on the photo's exposure when the lights are the basis coefficients
  // (relative: they sum to 1 per channel, the photo's brightness lives in S's reflectance):
  // white = the white-patch rule, the photo's brightest reflectance on S (photo / I_S) is
  // white_reflectance (step 4 of the header comment); fixed = `exposure` alone. Explicit
  // point lights are absolute: always fixed.
  enum class ExposureRule { fixed, white };
  ExposureRule exposure_rule = ExposureRule::white;
  double white_reflectance = 0.7; // the reflectance the brightest S pixels are taken to have ((0, 1]; measured choice, docs/transfer.md)
  double white_percentile = 95;   // "brightest": this percentile of S's per-pixel reflectance ((0, 100]; 95: 99 caught specular specks, docs)
  cv::Vec3f color{0.6f, 0.6f, 0.6f}; // E's albedo (sRGB, [0, 1]) when there is no texture
  bool shadows_on_object = true;  // false: E is rendered without S as a caster (no shadow of S on E)
  bool receive_shadows = true;    // false: C = 1 (the object is pasted without a shadow; a baseline)
  bool flat_object = false;       // true: E's shading is the mean of I_S over S's pixels, uniform (an "ambient only" baseline)
  // Basis lights below the support plane (the plane through the hit point, normal up; point
  // lights at or below it) in E's render. The photo shows their light only on S's sideways
  // and downward faces (the up-facing support gets none), where a light at elevation -e and
  // its mirror at +e give the same cosine: they stand for light the fit could not place
  // above the plane (a weak fill, the lower sky). unshadowed (default) = E is lit by them
  // without S as their caster (E's sideways faces get what S's do, E's top nothing, as S's
  // top); shadowed = as they are, S blocks them from E; ambient = their total weight
  // becomes a uniform term for E, Σ w / 4 (a sky of that weight on an open face). I_S and
  // I_S* (the ratio C) always use the estimate as fitted. Measured, docs/transfer.md.
  enum class BelowSupport { shadowed, unshadowed, ambient };
  BelowSupport below_support = BelowSupport::unshadowed;
  bool grey_lights = true;        // basis lights: each light's three channel coefficients replaced by their mean (white lights: the estimate's channels are solved apart, each sums to 1; measured, docs)
  double min_coefficient = 0;     // basis lights whose largest channel coefficient is at most this fraction of the strongest light's are left out (0: every non-zero light, exact; [0, 1))
  std::string keep_intermediates; // "" = none; else a folder for I_S.exr, I_S_star.exr, C.exr, object.exr, object_mask.png
  void check() const;             // throws InvalidArgument naming the field
};

struct InsertResult {
  cv::Mat edited;        // CV_32FC3 sRGB in [0, 1]: the photo with E inserted
  cv::Mat edited_linear; // CV_32FC3 linear RGB of the same
  cv::Mat ratio;         // CV_32FC3 C = I_S* / I_S (1 where guarded or off S)
  cv::Mat shading_s, shading_s_star, shading_e;  // CV_32FC3 I_S, I_S*, I_E (0 where the mesh does not cover)
  cv::Mat object_mask;   // CV_8UC1 255 where E is in front (its alpha > 0)
  cv::Mat alpha;         // CV_32FC1 E's alpha in the composite
  cv::Vec3d hit{0, 0, 0};    // the world point E stands on
  io::Mesh object;       // E as placed (world coordinates)
  int lights_rendered = 0;
  int guarded_pixels = 0;    // S pixels where I_S < min_shading (C set to 1)
  int shadow_pixels = 0;     // S pixels (not behind E) with C < 0.95 in some channel
  double auto_exposure = 1; // the white-patch factor g (1 with ExposureRule::fixed or explicit lights); E = albedo × I_E × exposure × g
  int white_pixels = 0;     // S pixels the white-patch percentile was taken over
  nlohmann::json summary;
};

// Places `object` (E; with UVs when `texture` is given) per options.at/scale/rotate_deg on
// the source's S and renders the insertion into `photo` (RGB or RGBA float in [0, 1], sRGB,
// the size of the source camera). `lights` (null: the source's estimate) may be explicit.
// InvalidInput with subjects "image", "at", "object", "texture", "scale" for bad input;
// nothing is written (keep_intermediates is written at the end).
InsertResult insertObject(cl::Context& ctx, const InsertSource& source, const cv::Mat& photo, const io::Mesh& object,
                          const cv::Mat& texture, const InsertOptions& options, const InsertLights* lights = nullptr);

// The placement of step 1: E moved onto `hit` (see the header comment). Pure geometry.
io::Mesh placeObject(const io::Mesh& object, const cv::Vec3d& hit, const cv::Vec3d& up, double scale, double rotate_deg);

// The world point where the ray of photo pixel `at` meets S (InvalidInput "at" when the
// pixel is outside the photo or S does not cover it).
cv::Vec3d castRay(cl::Context& ctx, const io::Mesh& shape, const geom::Camera& camera, cv::Point2d at);

// sRGB (IEC 61966-2-1) -> linear and back on every channel of every pixel, any channel count:
// illumination.h's srgbToLinear / linearToSrgb under the names insertion's callers use.
cv::Mat decodeSrgb(const cv::Mat& srgb);
cv::Mat encodeSrgb(const cv::Mat& linear);

// Helpers for demos and tests: an axis-aligned box of the given half extents centred at the
// origin (12 triangles, one part "box", each side's UVs spanning [0, 1]²), and the photo pixel
// of S nearest the centroid of S's pixels whose face normal is within 25° of `up` (a
// surface the object can stand on), seen from above; InvalidInput "at" when there is none.
io::Mesh boxMesh(const cv::Vec3d& half_extents);
cv::Point upFacingPixel(cl::Context& ctx, const io::Mesh& shape, const geom::Camera& camera, const cv::Vec3d& up);

}  // namespace retex::transfer
