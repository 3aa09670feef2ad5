#pragma once
// Point sets and point tracks as JSON (docs/video.md "Point tracking").
//
// points.json (read): {"points": [[x, y], ...]} or {"points": [{"id": 3, "x": .., "y": ..}, ...]}
//   (the two forms may not be mixed; ids are optional — an entry without one gets its
//   index — and must be unique integers; coordinates finite numbers, pixels with centres
//   at integers). Other top-level keys are ignored.
// tracks.json (written): {"format": "retex-tracks", "version": 1, "key_frame": K, "frames": F,
//   "points": [{"id": .., "track": [[x, y, confidence] or null, ... one per frame]}]}
//   null = the point is lost (or not yet found) in that frame.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace retex::io {

struct PointSet {
  std::vector<int> ids;             // one per point (the index when the file gives none)
  std::vector<cv::Point2f> points;  // positions
};

struct TrackSample {
  cv::Point2f pos;          // position in the frame
  float confidence = 0.0f;  // in [0, 1]
  bool valid = false;       // false: lost or not tracked in this frame (written as null)
};

struct Tracks {
  int key_frame = 0;                                // frame the points were given in
  int frames = 0;                                   // number of frames
  std::vector<int> ids;                             // one per point
  std::vector<std::vector<TrackSample>> samples;    // [frame][point]
};

// Parses points.json bytes; `subject` names the file in errors (InvalidInput).
PointSet parsePoints(std::string_view bytes, const std::string& subject);
// Reads points.json (InvalidInput when unreadable or malformed).
PointSet readPoints(const std::filesystem::path& path);

// tracks.json text (checks shapes: one id per point, `frames` rows of ids.size()).
std::string tracksToJson(const Tracks& tracks);
// Parses tracks.json bytes (for tests and tools; InvalidInput when malformed).
Tracks parseTracks(std::string_view bytes, const std::string& subject);
// Writes tracks.json via a temporary file and rename.
void writeTracks(const std::filesystem::path& path, const Tracks& tracks);

}  // namespace retex::io
