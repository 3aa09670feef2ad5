#pragma once
// Hand corrections of tracked trajectories as JSON (Guo et al. §4.1.2: "drag the badly drifted
// points to their right positions"; docs/retexture.md "Video: local and global optimization").
//
// corrections.json (read):
//   {"corrections": [{"frame": 12, "point": 3, "x": 101.5, "y": 40.25}, ...]}
// frame: 0-based frame index of the clip; point: the mesh vertex (trajectory) index; x, y:
// its position in that frame, pixels with centres at integers. An empty array is allowed (no
// corrections). The same (frame, point) twice is an error. Other keys (top level and per
// entry) are ignored, so a tool may add e.g. "comment" or "format".
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace retex::io {

// One hand-dragged sample of a trajectory.
struct TrajectoryCorrection {
  int frame = 0;    // frame index (0-based)
  int point = 0;    // trajectory / mesh vertex index
  cv::Point2f pos;  // corrected position in that frame (pixels)
};

// The clip a corrections file must fit; a negative field is not checked.
struct CorrectionLimits {
  int frames = -1;  // frame must be < frames
  int points = -1;  // point must be < points
};

// Parses corrections.json bytes; `subject` names the file in every error (InvalidInput):
// not JSON, no "corrections" array, an entry without frame/point/x/y, a non-integer or negative
// index, a frame or point out of `limits`, a non-finite coordinate, a duplicate (frame, point).
// Entries come back in the file's order.
std::vector<TrajectoryCorrection> parseCorrections(std::string_view bytes, const std::string& subject,
                                                   const CorrectionLimits& limits = {});
// Reads corrections.json (InvalidInput naming the path when unreadable or malformed).
std::vector<TrajectoryCorrection> readCorrections(const std::filesystem::path& path,
                                                  const CorrectionLimits& limits = {});

}  // namespace retex::io
