#!/usr/bin/env python3
"""Gatherers at equal time on one light set: relMSE against a path-traced reference.

For each scene and light count, every --methods entry renders one light set (`--iterations 1`)
at each --spp count; the time is preparation plus render. Each method after the first is then
compared with the first at equal time: its relMSE over the first's, log-log interpolated at the
first's curve (only where the two curves overlap in time). References are path-traced for
--ref-time seconds at SIZE^2 and kept in --out (reused when present).

    python3 bench/bench_gatherers.py --scenes builtin:cornell_glossy,builtin:glossy_room \\
        --methods vsl-cuts,vsl-tree --lights 3000,30000 --size 64
"""
import argparse
import json
import math
import os
import subprocess
import sys


def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("bench_gatherers: failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), r.stdout))


def at(curve, t):
    """relMSE of a (time, relMSE) curve at time t, log-log between its runs; None outside."""
    pts = sorted(curve)
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        if t0 <= t <= t1:
            u = (math.log(t) - math.log(t0)) / (math.log(t1) - math.log(t0)) if t1 > t0 else 0.0
            return math.exp((1 - u) * math.log(e0) + u * math.log(e1))
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default="build/cli/vslcuts")
    ap.add_argument("--scenes", default="builtin:cornell_glossy,builtin:glossy_room")
    ap.add_argument("--methods", default="vsl-cuts,vsl-tree")
    ap.add_argument("--lights", default="3000,30000")
    ap.add_argument("--spp", default="1,2,4,8,16")
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--ref-time", type=float, default=90)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default="build/bench_gatherers")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    methods = a.methods.split(",")
    result = []
    for scene in a.scenes.split(","):
        name = scene.replace("builtin:", "").replace("/", "_").replace(".gltf", "")
        ref = os.path.join(a.out, name + "_ref.exr")
        if not os.path.exists(ref):
            print("%s: reference, path tracer for %g s" % (scene, a.ref_time), flush=True)
            run([a.cli, "render", scene, "--method", "pt", "--width", str(a.size), "--height", str(a.size),
                 "--time", str(a.ref_time), "--seed", "11", "-o", ref, "--no-png", "-q"])
        for lights in a.lights.split(","):
            curves = {}
            for m in methods:
                pts = []
                for spp in a.spp.split(","):
                    js, exr = os.path.join(a.out, "run.json"), os.path.join(a.out, "run.exr")
                    run([a.cli, "render", scene, "--method", m, "--lights", lights, "--width", str(a.size),
                         "--height", str(a.size), "--spp", spp, "--iterations", "1", "--seed", str(a.seed),
                         "--reference", ref, "-q", "--no-png", "-o", exr, "--stats", js])
                    with open(js) as f:
                        d = json.load(f)
                    pts.append((d["time"]["prepare"] + d["time"]["render"], d["error"]["relmse"],
                                d["error"]["mean_luminance_ratio"]))
                curves[m] = pts
                print("%s %s lights %-9s %s" % (scene, lights, m, "  ".join("%.2f s: %.4g (mean %.3f)" % p for p in pts)),
                      flush=True)
            base = [(t, e) for t, e, _ in curves[methods[0]]]
            for m in methods[1:]:
                ratios = [(t, e / at(base, t)) for t, e, _ in curves[m] if at(base, t)]
                print("  %s relMSE / %s's at equal time: %s" % (m, methods[0], ", ".join("%.2f s: %.3gx" % r for r in ratios)
                                                              or "no overlap"), flush=True)
                result.append({"scene": scene, "lights": int(lights), "method": m, "against": methods[0],
                               "ratios": ratios})
            result.append({"scene": scene, "lights": int(lights), "curves": curves})
    with open(os.path.join(a.out, "gatherers.json"), "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
