#pragma once
// The loaders the libFuzzer targets drive (tests/fuzz/fuzz_main.cpp, one executable per
// entry) and the normal suite replays over tests/fuzz/corpus and tests/fuzz/regressions
// (tests/io/fuzz_replay_test.cpp). Both use this table, so they cannot diverge.
//
// An entry either returns (the input was accepted) or throws retex::Error (rejected).
// Anything else — another exception, a crash, UB, a leak, a huge allocation — is a finding.
#include <cstdlib>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "batch/manifest.h"
#include "core/error.h"
#include "geom/camera.h"
#include "geom/colmap.h"
#include "io/exr.h"
#include "io/flo.h"
#include "io/image.h"
#include "io/mesh.h"
#include "io/mesh_io.h"
#include "io/mtl.h"
#include "io/points_json.h"
#include "io/corrections_json.h"
#include "io/video.h"
#include "io/volume_model.h"
#include "pipelines/retexture/video.h"
#include "pipelines/transfer/insert.h"

namespace retex::fuzz {

// A mesh file as readMesh reads it: the format's parser, then buildMesh.
inline void buildParsed(const io::MeshData& data, const std::string& subject) {
  (void)io::buildMesh(data, io::MeshReadOptions{}.buildOptions(), subject);
}

// PNG / JPEG / TIFF (whatever the bytes' magic says) through decodeImage.
inline void image(std::string_view bytes) { (void)io::decodeImage(bytes, "fuzz-input"); }

// OpenEXR bytes through decodeExr (the memory twin of readExr).
inline void exr(std::string_view bytes) { (void)io::decodeExr(bytes, "fuzz-input.exr"); }

inline void obj(std::string_view bytes) { buildParsed(io::parseObj(bytes, "fuzz-input.obj"), "fuzz-input.obj"); }
inline void ply(std::string_view bytes) { buildParsed(io::parsePly(bytes, "fuzz-input.ply"), "fuzz-input.ply"); }
inline void off(std::string_view bytes) { buildParsed(io::parseOff(bytes, "fuzz-input.off"), "fuzz-input.off"); }

// A camera file as readCamera reads it: JSON parse (its errors -> InvalidInput), then cameraFromJson.
inline void cameraJson(std::string_view bytes) {
  const std::string subject = "fuzz-input.json";
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(bytes.begin(), bytes.end());
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(std::string("camera file is not valid JSON: ") + e.what(), subject);
  }
  (void)geom::cameraFromJson(j, subject);
}

// An MTL material library as convert reads it (newmtl, Kd, d / Tr, map_Kd and its options).
inline void mtl(std::string_view bytes) { (void)io::parseMtl(bytes, "fuzz-input.mtl"); }
// A COLMAP text model as readColmapCamera reads it: the bytes before the first NUL are
// cameras.txt, the rest images.txt; both parsed, then the camera of each image (the first
// 16) converted.
inline void colmap(std::string_view bytes) {
  const size_t nul = bytes.find('\0');
  const std::string_view cameras_text = bytes.substr(0, nul);
  const std::string_view images_text = nul == std::string_view::npos ? std::string_view() : bytes.substr(nul + 1);
  const auto cameras = geom::parseColmapCameras(cameras_text, "fuzz-cameras.txt");
  const auto images = geom::parseColmapImages(images_text, "fuzz-images.txt");
  for (size_t i = 0; i < images.size() && i < 16; ++i) (void)geom::colmapCamera(cameras, images[i], "fuzz-cameras.txt");
}

// A Middlebury .flo flow file through decodeFlo (the memory twin of readFlo).
inline void flo(std::string_view bytes) { (void)io::decodeFlo(bytes, "fuzz-input.flo"); }
// points.json as `retex track --points` reads it; tracks.json as parseTracks reads it.
inline void pointsJson(std::string_view bytes) { (void)io::parsePoints(bytes, "fuzz-points.json"); }
inline void tracksJson(std::string_view bytes) { (void)io::parseTracks(bytes, "fuzz-tracks.json"); }
// corrections.json as `retex retexture video --corrections` reads it, against a 1000-frame, 100000-point clip.
inline void correctionsJson(std::string_view bytes) {
  (void)io::parseCorrections(bytes, "fuzz-corrections.json", io::CorrectionLimits{1000, 100000});
}
// A video file's bytes as openFrameSource reads a file (the FFmpeg module, found as retex
// finds it): open (probe, demux every packet, open the decoder), read up to 8 frames, seek to
// the middle frame and read it.
inline void video(std::string_view bytes) {
  auto src = io::openVideoMemory(bytes, "fuzz-input.mp4");
  cv::Mat frame;
  for (int i = 0; i < 8 && src->read(frame); ++i) {
  }
  src->seek(src->info().frame_count / 2);
  (void)src->read(frame);
}

// A volumetric-illustration model file's JSON as loadVolumeModel parses it (before opening the
// files it names), then written and parsed back (must round-trip).
inline void volumeModel(std::string_view bytes) {
  const io::VolumeModel m = io::parseVolumeModel(bytes, "fuzz-model.json");
  const std::string text = io::formatVolumeModel(m);
  if (io::formatVolumeModel(io::parseVolumeModel(text, "fuzz-model.json")) != text) std::abort();
}

// A batch manifest (lib/batch/manifest.h), with small expansion limits; globs resolve under a
// folder that does not exist.
inline void batchManifest(std::string_view bytes) {
  batch::ManifestLimits limits;
  limits.max_jobs = 20000;
  limits.max_glob_matches = 1000;
  (void)batch::parseManifest(std::string(bytes), "/nonexistent-retex-fuzz-base", "fuzz-input", limits);
}

// The JSON files `retex insert` reads beyond a camera: a transfer's illumination.json
// "basis" record (basisSettingsFromJson) and a --lights file (readPointLights).
inline void insertJson(std::string_view bytes) {
  const std::string subject = "fuzz-input.json";
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(bytes.begin(), bytes.end());
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(std::string("not valid JSON: ") + e.what(), subject);
  }
  bool accepted = false;
  try {
    (void)transfer::basisSettingsFromJson(j, subject);
    accepted = true;
  } catch (const Error&) {
  }
  try {
    (void)transfer::readPointLights(j, {0, 0, 0}, subject);
    accepted = true;
  } catch (const Error&) {
    if (!accepted) throw;
  }
}

// A saved video track's video_track.json (`retex retexture video --keep-intermediates`) as
// loadVideoTrack parses it before reading the EXR / PNG files it names (any key accepted).
inline void videoTrackJson(std::string_view bytes) { (void)retexture::parseVideoTrack(bytes, "fuzz-video_track.json"); }

struct Entry {
  const char* target;  // executable name and folder under tests/fuzz/corpus and tests/fuzz/regressions
  void (*run)(std::string_view bytes);
};

inline constexpr Entry kEntries[] = {
    {"fuzz_image", image}, {"fuzz_exr", exr}, {"fuzz_obj", obj},
    {"fuzz_ply", ply},     {"fuzz_off", off}, {"fuzz_camera_json", cameraJson},
    {"fuzz_mtl", mtl},
    {"fuzz_colmap", colmap},
    {"fuzz_flo", flo},
    {"fuzz_points_json", pointsJson}, {"fuzz_tracks_json", tracksJson},
    {"fuzz_corrections_json", correctionsJson},
    {"fuzz_video", video},
    {"fuzz_volume_model", volumeModel},
    {"fuzz_batch_manifest", batchManifest},
    {"fuzz_insert_json", insertJson},
    {"fuzz_video_track_json", videoTrackJson},
};

}  // namespace retex::fuzz
