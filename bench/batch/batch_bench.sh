#!/usr/bin/env bash
# retex batch figures (bench/README.md "retex batch"): the bundled sample's transfer + its
# propagation to a generated collection of N meshes, with 1 and 2 local workers, and the
# per-job overhead of the in-process and --isolate modes on tiny synth jobs.
# Usage: bench/batch/batch_bench.sh BUILD_DIR WORK_DIR [N=50] [CASES="one two overhead"]   (JSON lines on stdout)
# ("two" reuses the transfer of "one": run "one" first, in the same WORK_DIR.)
set -euo pipefail
build=$(realpath "$1"); work=$2; n=${3:-50}; cases=${4:-one two overhead}
src=$(cd "$(dirname "$0")/../.." && pwd)
retex=$build/apps/retex/retex
sample=$src/apps/retex/sample/pello_permissive
mkdir -p "$work" && cd "$work" && work=$(pwd)
rm -rf out2 tiny_inproc tiny_isolate textures
[[ $cases == *one* ]] && rm -rf meshes out1
[ -d meshes ] || python3 "$src/bench/batch/make_collection.py" -n "$n" -o meshes
cat > collection.json <<JSON
{"retex_batch": 1,
 "jobs": [{"name": "chair", "command": "transfer",
           "options": {"--image": "$sample/photo.png", "--shape": "$sample/proxy.obj", "--camera": "$sample/camera.json",
                       "--up": "z", "--texture-size": 256}}],
 "generate": [{"name": "p-{mesh.stem}", "command": "propagate", "for_each": {"mesh": {"glob": "meshes/*.obj"}},
               "options": {"--from": "@chair", "--shapes": ["{mesh}"]}}]}
JSON
stat() {  # label, out dir, workers, elapsed ms -> one JSON line with the per-job times from the markers
  python3 - "$@" <<'PY'
import json, sys, glob, os
label, out, workers, elapsed = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
times = {os.path.basename(os.path.dirname(p)): json.load(open(p))["time_ms"] for p in glob.glob(out + "/jobs/*/done.json")}
cmd = {}
for p in glob.glob(out + "/jobs/*/summary.json"):
    s = json.load(open(p)); cs = s.get("command_summary") or {}
    cmd[s["job"]] = cs.get("timings_ms", {}).get("total", 0.0)
props = [t for k, t in times.items() if k.startswith("p-") or k.startswith("t-")]
print(json.dumps({"case": label, "workers": workers, "jobs": len(props), "elapsed_ms": elapsed,
                  "jobs_per_minute": len(props) / (elapsed / 60000.0) if elapsed else None,
                  "mean_job_ms": sum(props) / max(1, len(props)),
                  "mean_command_total_ms": sum(v for k, v in cmd.items() if k.startswith(("p-", "t-"))) / max(1, len(props)),
                  "transfer_ms": times.get("chair")}))
PY
}
now() { date +%s%3N; }
# 1 worker: the transfer, then the N propagations (the propagation phase timed from the end of the transfer).
if [[ $cases == *one* ]]; then
t0=$(now)
"$retex" batch collection.json -o out1 --workers 1 --quiet >/dev/null
t1=$(now)
tr=$(python3 -c "import json;print(json.load(open('out1/jobs/chair/done.json'))['time_ms'])")
stat propagate_1_worker out1 1 "$(python3 -c "print($t1 - $t0 - $tr)")"
fi
# 2 workers on the same transfer (its job folder copied: its done marker is valid, it is skipped).
if [[ $cases == *two* ]]; then
mkdir -p out2/jobs && cp -r out1/jobs/chair out2/jobs/
t0=$(now)
"$retex" batch collection.json -o out2 --workers 2 --quiet >/dev/null
t1=$(now)
stat propagate_2_workers out2 2 "$((t1 - t0))"
fi
[[ $cases == *overhead* ]] || exit 0
# Per-job overhead: 20 tiny synth jobs, in-process vs --isolate (1 worker).
mkdir -p textures && cp "$sample/shading.png" textures/shading.png
cat > tiny.json <<JSON
{"retex_batch": 1, "generate": [{"name": "t-{i}", "command": "synth", "for_each": {"i": [$(seq -s, 1 20)]},
  "options": {"--exemplar": "textures/shading.png", "--size": "32x32", "--seed": "{i}"}}]}
JSON
for mode in inproc isolate; do
  flag=""; [ $mode = isolate ] && flag="--isolate"
  t0=$(now)
  "$retex" batch tiny.json -o tiny_$mode --quiet $flag >/dev/null
  t1=$(now)
  stat "tiny_synth_$mode" tiny_$mode 1 "$((t1 - t0))"
done
