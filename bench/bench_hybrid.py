#!/usr/bin/env python3
"""The best image for the time: the path tracer, estimator A (the depth-1 lights gathered, today's
progressive many-light methods), estimator B (`--first-bounce trace`: one bounce traced, lights
of depth >= 2 gathered) and `--method auto` at equal time (docs/hybrid.md).

For each scene (builtin:NAME or a glTF path), at SIZE^2:
1. Two path-traced references of --ref-time seconds (kept in --out and reused, as in
   bench_progressive.py); the first is the reference, the pair gives its floor.
2. The path tracer's curve (one render continued over a doubling schedule up to the longest
   --times entry), and each --methods entry rendered for each --times entry with --reference
   (a many-light method's stats hold the error after every iteration).
3. Printed per method and budget: the end relMSE and mean ratio, the slope of relMSE against time
   over the run's last two decades (raw and with the floor subtracted), the speed against the
   path tracer at equal error (its time to reach e over the method's, for e in 1e-2, 3e-3, 1e-3,
   3e-4 where both reach it), and "x pt": the path tracer's relMSE at the method's end time over
   the method's (above 1: the method is ahead).
A method entry is NAME=ARGS, e.g. "B=vsl-cuts --first-bounce trace"; a bare name is a --method.

    /usr/bin/python3 bench/bench_hybrid.py --scenes builtin:spot_room_wide,builtin:spot_room_patch,builtin:glossy_room \\
        --size 64 --times 10,30 --ref-time 300
Writes OUT/SCENE/hybrid.json and OUT/summary.json.
"""
import argparse
import json
import math
import os
import shlex
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_progressive as bp  # noqa: E402

DEFAULT_METHODS = ["auto=auto", "B=vsl-cuts --first-bounce trace", "A=vsl-cuts", "vpl-cuts"]
ERRORS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4)


def pt_at(curve, t):
    """The path tracer's relMSE at time t, log-log between its points (its curve's ends beyond)."""
    pts = sorted((a, b) for a, b, *_ in curve)
    if t <= pts[0][0]:
        return pts[0][1] * pts[0][0] / t  # slope -1 before the first point
    for (t0, v0), (t1, v1) in zip(pts, pts[1:]):
        if t0 <= t <= t1:
            u = (math.log(t) - math.log(t0)) / (math.log(t1) - math.log(t0))
            return math.exp((1 - u) * math.log(v0) + u * math.log(v1))
    return pts[-1][1] * pts[-1][0] / t


def run_method(a, scene, d, ref, name, spec, budget):
    args = shlex.split(spec)
    method, extra = args[0], args[1:]
    exr, js = os.path.join(d, "%s_%gs.exr" % (name, budget)), os.path.join(d, "%s_%gs.json" % (name, budget))
    cmd = [a.cli, "render", scene, "--method", method, "--width", str(a.size), "--height", str(a.size),
           "--seed", "7", "--time", str(budget), "--reference", ref, "-o", exr, "--stats", js, "--no-png", "-q"]
    if method != "pt":
        cmd += ["--lights", str(a.lights), "--spp", str(a.spp)]
    bp.run(cmd + extra)
    st = bp.stats(js)
    its = st.get("iterations", {}).get("per_iteration")
    if its:
        curve = [(e["elapsed"], e["relmse"], e["mean_luminance_ratio"]) for e in its]
    else:  # one image (the path tracer, or auto when it picks it): its end point alone
        m = bp.compare(a.cli, exr, ref)
        curve = [(st["time"]["render"] + st["time"].get("prepare", 0), m["relmse"], m["mean_luminance_ratio"])]
    return st, curve


def bench_scene(a, scene):
    name = scene.replace("builtin:", "").replace("/", "_").replace(".gltf", "").replace(".glb", "")
    d = os.path.join(a.out, name)
    os.makedirs(d, exist_ok=True)
    print("%s (%dx%d, budgets %s s)" % (scene, a.size, a.size, ",".join("%g" % t for t in a.times)), flush=True)
    pa = argparse.Namespace(**vars(a))
    refA = bp.reference(pa, scene, d, "A", 101, a.ref_time)
    refB = bp.reference(pa, scene, d, "B", 202, a.ref_time)
    floor = bp.compare(a.cli, refB, refA)["relmse"] / 2
    print("  reference floor: %.3g" % floor, flush=True)
    pa.time = max(a.times)
    pt = bp.pt_curve(pa, scene, d, refA)
    out = {"scene": scene, "size": a.size, "floor": floor, "pt": pt, "methods": {}}
    print("  %-8s %6s %10s %8s %7s %7s %7s  %s" % ("method", "budget", "relMSE", "mean", "slope", "-floor", "x pt",
                                                  "speed vs pt at equal error"))
    print("  %-8s %6g %10.3g %8.4f" % ("pt", pt[-1][0], pt[-1][1], pt[-1][2]))
    for entry in a.methods:
        label, spec = entry.split("=", 1) if "=" in entry else (entry, entry)
        for budget in a.times:
            st, curve = run_method(a, scene, d, refA, label, spec, budget)
            speed = {}
            for e in ERRORS:
                tp, tm = bp.first_time_at([(t, v) for t, v, _ in pt], e), bp.first_time_at([(t, v) for t, v, _ in curve], e)
                if tp and tm:
                    speed["%g" % e] = tp / tm
            tEnd, vEnd, mEnd = curve[-1]
            r = {"curve": curve, "relmse_end": vEnd, "mean_ratio_end": mEnd, "time_end": tEnd,
                 "slope": bp.slope([(t, v) for t, v, _ in curve], tEnd) if len(curve) > 2 else None,
                 "slope_floor_subtracted": bp.slope([(t, v) for t, v, _ in curve], tEnd, floor=floor) if len(curve) > 2 else None,
                 "x_pt": pt_at(pt, tEnd) / vEnd if vEnd > 0 else None, "speedup_vs_pt": speed,
                 "plan": st.get("auto", {}).get("estimators")}
            out["methods"]["%s@%g" % (label, budget)] = r
            fmt = lambda x: "-" if x is None else "%.2f" % x
            print("  %-8s %6g %10.3g %8.4f %7s %7s %7s  %s" % (label, budget, vEnd, mEnd, fmt(r["slope"]),
                  fmt(r["slope_floor_subtracted"]), fmt(r["x_pt"]),
                  ", ".join("%s: %.2fx" % kv for kv in speed.items()) or "-"), flush=True)
            if r["plan"]:
                print("           auto: %s; tiles %s" % (", ".join("%s %.0f%%" % (k, 100 * v["share"]) for k, v in r["plan"].items()),
                                                        st["auto"].get("tile_map", "")), flush=True)
    with open(os.path.join(d, "hybrid.json"), "w") as f:
        json.dump(out, f, indent=1)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default="build/cli/vslcuts")
    ap.add_argument("--scenes", default="builtin:spot_room_wide,builtin:spot_room_patch,builtin:glossy_room")
    ap.add_argument("--methods", default=";".join(DEFAULT_METHODS), help="entries separated by ';'")
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--times", default="10,30", help="budgets in seconds, comma-separated")
    ap.add_argument("--ref-time", type=float, default=300)
    ap.add_argument("--ref-extend", type=float, default=0)
    ap.add_argument("--pt-start", type=float, default=1.0)
    ap.add_argument("--lights", type=int, default=10000)
    ap.add_argument("--spp", type=int, default=1, help="samples per iteration of the many-light methods")
    ap.add_argument("--out", default="build/bench_hybrid")
    a = ap.parse_args()
    a.methods = [m.strip() for m in a.methods.split(";") if m.strip()]
    a.times = [float(t) for t in a.times.split(",")]
    summary = [bench_scene(a, s) for s in a.scenes.split(",")]
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()
