#!/usr/bin/env python3
"""Memory per virtual light, measured by peak RSS, against the estimate the CLI refuses
impossible runs with.

For each method, renders the glossy room at 16x16, 1 spp with --lights N for a small N0 and the
given counts (view culling off, so every traced light is kept) and reads the peak resident set
from --stats; bytes per light = (peak(N) - peak(N0)) / (lights(N) - lights(N0)), which leaves out
the scene, the BVH and the threads. Prints it beside the estimate (`memory.estimate_bytes_per_light`).

    python3 bench/bench_memory.py                      # 10^5 and 10^6 lights
    python3 bench/bench_memory.py --counts 100000      # quicker
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile


def stats(cli, method, n, tmp, extra):
    st = os.path.join(tmp, "%s_%d.json" % (method, n))
    cmd = [cli, "render", "builtin:glossy_room", "--method", method, "--lights", str(n), "--width", "16",
           "--height", "16", "--spp", "1", "--cull-view", "false", "-q", "--no-png", "-o",
           os.path.join(tmp, "m.exr"), "--stats", st] + extra
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("bench_memory: failed: %s\n%s" % (" ".join(cmd), r.stdout))
    return json.load(open(st))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default="build/cli/vslcuts")
    ap.add_argument("--methods", default="vpl-cuts,vsl,vsl-cuts,vsl-mrcs")
    ap.add_argument("--counts", default="100000,1000000")
    ap.add_argument("--base", type=int, default=1000)
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="bench_memory_")
    counts = [int(c) for c in a.counts.split(",")]
    print("machine: %s, %d cores; glossy room, 16x16, 1 spp, no view culling" % (os.uname().nodename, os.cpu_count()))
    print("%-10s %10s %12s %14s %14s %8s" % ("method", "lights", "peak RSS MB", "B/light meas.", "B/light est.",
                                              "est/meas"))
    for m in a.methods.split(","):
        # MRCS at 10^6 lights renders 300 rows x 10^6 lights first: minutes; its figure per light
        # does not change with the count.
        extra = ["--rows", "300"] if "mrcs" in m else []
        base = stats(a.cli, m, a.base, tmp, extra)
        for n in counts:
            if "mrcs" in m and n > 100000:
                continue
            j = stats(a.cli, m, n, tmp, extra)
            dl = j["many_light"]["lights"] - base["many_light"]["lights"]
            meas = (j["memory"]["peak_rss"] - base["memory"]["peak_rss"]) / max(dl, 1)
            est = j["memory"]["estimate_bytes_per_light"]
            print("%-10s %10d %12.1f %14.0f %14.0f %8.2f" % (m, j["many_light"]["lights"], j["memory"]["peak_rss"] / 1e6,
                                                          meas, est, est / meas if meas > 0 else float("nan")))


if __name__ == "__main__":
    main()
