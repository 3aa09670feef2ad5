#!/usr/bin/env bash
# retex bootstrap: installs missing Debian 12 packages, builds Release, then runs
#   ./setup.sh demo   -> `retex demo` on the bundled sample (outputs in ./out/demo)
#   ./setup.sh test   -> the whole CTest suite
#   ./setup.sh build  -> only install + build
# Works as root on a fresh Debian 12 machine (uses sudo when not root).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
BUILD="${RETEX_BUILD_DIR:-$ROOT/build}"
JOBS="${RETEX_JOBS:-$(nproc)}"
MODE="${1:-build}"
shift || true

# Build tools and every library the project links, by Debian package name.
PACKAGES=(
  build-essential cmake pkg-config
  pocl-opencl-icd ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers clinfo
  libopencv-dev libeigen3-dev libopenmesh-dev libopenexr-dev
  catch2 libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev libtinygltf-dev
  # Debian's ImathTargets.cmake (pulled in by OpenEXR's config) names the PyImath library
  # that this package ships; without it every configure prints a missing-file warning.
  python3-imath
  # CGAL's 2D constrained Delaunay triangulation meshes the retexturing region (Guo et al. §3.1).
  libcgal-dev
  # PNG / JPEG / TIFF I/O directly (lib/io/codecs.cpp) instead of through OpenCV's imgcodecs,
  # whose GDAL dependency loads ~140 shared libraries (~0.1 s in every retex process).
  libpng-dev libjpeg62-turbo-dev libtiff-dev
  # Video files (lib/io/video_ffmpeg.cpp, the dlopen()ed module retex_video_ffmpeg): demuxing,
  # decoding, H.264 encoding (libavcodec's libx264) and pixel conversion.
  libavformat-dev libavcodec-dev libswscale-dev libavutil-dev
  # Volumetric illustration ground truth (tests/pipelines/volume, bench): POV-Ray renders planar
  # slices of the solid textures in ../shared/data/solid/ (true cross-sections); woods.inc
  # includes woodmaps.inc from povray-includes.
  povray povray-includes
  # retex batch across cluster nodes (lib/batch/mpi.cpp: mpirun / srun, rank 0 hands out jobs;
  # tested with mpirun -np 3) and the manifest's JSON Schema checked against the examples
  # (tests/batch/check_schema.py).
  openmpi-bin libopenmpi-dev python3-jsonschema
  # retex volume serve (lib/pipelines/volume/server.cpp): cpp-httplib serves the browser
  # interface, whose page uses three.js from libjs-three (served from the machine); the
  # end-to-end test drives it in headless Chromium (tests/pipelines/volume/browser_test.py).
  libcpp-httplib-dev libjs-three chromium chromium-driver python3-selenium
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "[setup] installing: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

echo "[setup] configuring and building (Release) in $BUILD"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD" -j "$JOBS"

case "$MODE" in
  build) ;;
  demo)
    # Outputs go to ./out/demo relative to the directory the command was run from.
    "$BUILD/apps/retex/retex" demo "$@"
    ;;
  test)
    ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" "$@"
    ;;
  *)
    echo "usage: ./setup.sh [build|demo|test] [extra args]" >&2
    exit 2
    ;;
esac
