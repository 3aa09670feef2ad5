#pragma once
// The cut model as a textured mesh: every top-level region's surface split by the cut
// (geom::splitByCut: the side on the stroke's left on screen, capped), the caps textured
// with the cross-section image through the cut parameterization.
#include <filesystem>

#include <opencv2/core.hpp>

#include "pipelines/volume/section.h"

namespace retex::volume {

// Parts: one per top-level region ("<name>", its colour) and "cut" (the cross-section).
// `section`: the synthesized image (CV_32FC4 or CV_32FC3) of the cut's size.
// Writes a glTF binary (.glb) or OBJ + MTL + PNG (.obj) by the extension; atomically.
// InvalidInput("stroke") when no surface has a part on the kept side.
void writeCutMesh(const std::filesystem::path& path, const VolumeModelData& model, const VolumeCut& cut,
                  const cv::Mat& section);

}  // namespace retex::volume
