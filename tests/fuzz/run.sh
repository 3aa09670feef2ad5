#!/usr/bin/env bash
# Runs libFuzzer targets one after another (see docs/testing.md):
#   tests/fuzz/run.sh BUILD_DIR SECONDS WORK_DIR [target...]   (default: every target)
# Each target starts from a copy of tests/fuzz/corpus/<target> in WORK_DIR/corpus/<target>
# (the committed corpus stays small) and writes WORK_DIR/<target>.log; crashing, leaking,
# slow (> 1 s) or memory-hungry (> 2 GB) inputs land in WORK_DIR/artifacts/<target>/.
# Exit status: 0 when every target ran clean, 1 otherwise. Not part of .ci/run.
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
build="$1" seconds="$2" work="$3"
shift 3
targets=("$@")
((${#targets[@]})) || targets=(fuzz_image fuzz_exr fuzz_obj fuzz_ply fuzz_off fuzz_camera_json fuzz_mtl fuzz_colmap fuzz_flo
                                fuzz_points_json fuzz_tracks_json fuzz_video)
(($#)) || targets+=(fuzz_corrections_json)  # the default list, continued: retexture video --corrections
(($#)) || targets+=(fuzz_volume_model fuzz_batch_manifest fuzz_insert_json fuzz_video_track_json)  # and the later readers
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
status=0
for t in "${targets[@]}"; do
  mkdir -p "$work/corpus/$t" "$work/artifacts/$t"
  cp -n "$here/corpus/$t"/* "$work/corpus/$t"/
  echo "== $t: ${seconds}s from $(ls "$work/corpus/$t" | wc -l) inputs"
  if "$build/tests/fuzz/$t" "$work/corpus/$t" -max_total_time="$seconds" -timeout=1 \
       -rss_limit_mb=2048 -malloc_limit_mb=2048 -print_final_stats=1 \
       -artifact_prefix="$work/artifacts/$t/" >"$work/$t.log" 2>&1; then
    echo "   clean: $(grep -E '^#[0-9]+.*DONE' "$work/$t.log" | tail -1)"
  else
    status=1
    echo "   FINDING: see $work/$t.log and $work/artifacts/$t/"
  fi
  grep -E 'stat::number_of_executed_units|stat::average_exec_per_sec|stat::peak_rss_mb' "$work/$t.log" | sed 's/^/   /'
done
exit $status
