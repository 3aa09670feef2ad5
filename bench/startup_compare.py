# Wall and CPU time of `retex devices` for two binaries, runs interleaved (base, new, new, base, ...)
# so that the load of a shared machine falls on both alike (bench/README.md "Video I/O"):
#   python3 bench/startup_compare.py N BASE_BINARY NEW_BINARY
import subprocess, time, statistics, sys, resource, json
n = int(sys.argv[1]) if len(sys.argv) > 1 else 200
bins = {"base": sys.argv[2] if len(sys.argv) > 2 else "/tmp/retex-base",
        "new": sys.argv[3] if len(sys.argv) > 3 else "build/apps/retex/retex"}
wall = {k: [] for k in bins}; cpu = {k: [] for k in bins}
for k in bins:  # warm-up
    for _ in range(5): subprocess.run([bins[k], "devices"], stdout=subprocess.DEVNULL)
for i in range(n):
    order = ["base", "new"] if i % 2 == 0 else ["new", "base"]
    for k in order:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([bins[k], "devices"], stdout=subprocess.DEVNULL, check=True)
        t1 = time.perf_counter()
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall[k].append((t1 - t0) * 1000)
        cpu[k].append(((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)) * 1000)
out = {}
for k in bins:
    w = wall[k]; c = cpu[k]
    out[k] = dict(mean=statistics.mean(w), median=statistics.median(w), min=min(w), stdev=statistics.stdev(w), cpu_mean=statistics.mean(c), cpu_median=statistics.median(c))
d = [wall["new"][i] - wall["base"][i] for i in range(n)]
out["paired_diff_median_ms"] = statistics.median(d); out["paired_diff_mean_ms"] = statistics.mean(d)
out["n"] = n
print(json.dumps(out, indent=1))
