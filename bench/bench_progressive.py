#!/usr/bin/env python3
"""Progressive many-light rendering against the path tracer: error against time.

For each scene (builtin:NAME or a .gltf path), at SIZE^2:
1. Two independent path-traced references A and B of --ref-time seconds each (kept in --out and
   reused when present). A is the reference; the floor it sets, its own relMSE, is estimated as
   relMSE(B vs A) / 2 (two independent estimates of equal variance).
2. The path tracer's curve: one render continued with --resume over a doubling time schedule up to
   --time, compared with A after each segment (the time is the render time summed).
3. Each --methods entry rendered progressively for --time seconds (`--time` on a many-light method:
   a new light set of --lights per iteration, --spp samples each), with --reference A: its stats
   hold the error after every iteration, so one run gives the whole curve.
4. The same methods as single light sets (`--iterations 1`) at --single-spp sample counts.

Printed per scene and method: the fitted log-log slope of relMSE against time over the last two
decades of the run (with and without the reference's floor subtracted), the mean luminance ratio
at the end, the preparation's share of an iteration, and the speed-up over the path tracer at
equal error (the time each first reaches relMSE e, for e in 1e-2 ... 1e-4 where both reach it).
Writes OUT/SCENE/curves.json and OUT/SCENE/relmse_vs_time.svg, and OUT/summary.json.

    python3 bench/bench_progressive.py --scenes builtin:glossy_room,builtin:spot_room_patch,builtin:spot_room_wide \\
        --size 128 --time 300 --ref-time 1800
    python3 bench/bench_progressive.py --sweep builtin:spot_room_patch --size 64 --time 30   # per-iteration settings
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
        sys.exit("bench_progressive: failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), r.stdout))
    return r.stdout


def compare(cli, test, ref):
    return json.loads(run([cli, "compare", test, ref, "--json"]))


def stats(path):
    with open(path) as f:
        return json.load(f)


def first_time_at(curve, e):
    """The time a (t, relMSE) curve first reaches e (log-log between the bracketing points)."""
    pts = sorted(curve)
    for k, (t, v) in enumerate(pts):
        if v <= e:
            if k == 0:
                return None  # below e from its first point on: no time to compare
            t0, v0 = pts[k - 1]
            u = (math.log(e) - math.log(v0)) / (math.log(v) - math.log(v0))
            return math.exp((1 - u) * math.log(t0) + u * math.log(t))
    return None


def slope(curve, tmax, decades=2.0, floor=0.0):
    """Least-squares slope of log(relMSE - floor) on log t over [tmax / 10^decades, tmax]."""
    pts = [(math.log(t), math.log(v - floor)) for t, v in curve if t >= tmax / 10 ** decades and v - floor > 0]
    if len(pts) < 3:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx > 0 else None


def svg(path, title, series, floor):
    """A log-log plot of the curves (no plotting library needed)."""
    xs = [t for _, pts, _ in series for t, _ in pts if t > 0]
    ys = [v for _, pts, _ in series for _, v in pts if v > 0] + ([floor] if floor > 0 else [])
    if not xs or not ys:
        return
    x0, x1 = math.log10(min(xs)), math.log10(max(xs))
    y0, y1 = math.log10(min(ys)), math.log10(max(ys))
    x1, y1 = max(x1, x0 + 1e-3), max(y1, y0 + 1e-3)
    W, H, L, B = 760, 480, 70, 50
    X = lambda t: L + (math.log10(t) - x0) / (x1 - x0) * (W - L - 200)
    Y = lambda v: H - B - (math.log10(v) - y0) / (y1 - y0) * (H - B - 30)
    colours = ["#000000", "#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"]
    out = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif" font-size="12">' % (W, H),
           '<rect width="100%" height="100%" fill="white"/>',
           '<text x="%d" y="18">%s</text>' % (L, title)]
    for d in range(int(math.floor(x0)), int(math.ceil(x1)) + 1):
        if x0 <= d <= x1:
            out.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#ddd"/><text x="%.1f" y="%d">%g s</text>'
                       % (X(10 ** d), 30, X(10 ** d), H - B, X(10 ** d) - 10, H - B + 16, 10 ** d))
    for d in range(int(math.floor(y0)), int(math.ceil(y1)) + 1):
        if y0 <= d <= y1:
            out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#ddd"/><text x="4" y="%.1f">1e%d</text>'
                       % (L, Y(10 ** d), W - 200, Y(10 ** d), Y(10 ** d) + 4, d))
    out.append('<text x="%d" y="%d">wall time (s)</text><text x="4" y="40">relMSE</text>' % (W // 2 - 80, H - 8))
    if floor > 0:
        out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#888" stroke-dasharray="4 3"/>'
                   % (L, Y(floor), W - 200, Y(floor)))
        series = series + [("reference floor", [], "dash")]
    for k, (label, pts, style) in enumerate(series):
        c = colours[k % len(colours)] if style != "dash" else "#888"
        if pts:
            d = " ".join("%.1f,%.1f" % (X(t), Y(v)) for t, v in sorted(pts) if t > 0 and v > 0)
            dash = ' stroke-dasharray="6 3"' if style == "single" else ""
            out.append('<polyline fill="none" stroke="%s" stroke-width="1.6"%s points="%s"/>' % (c, dash, d))
            if style == "single":
                out.extend('<circle cx="%.1f" cy="%.1f" r="2.5" fill="%s"/>' % (X(t), Y(v), c) for t, v in pts if v > 0)
        y = 40 + 18 * k
        out.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="%s" stroke-width="2"%s/><text x="%d" y="%d">%s</text>'
                   % (W - 190, y, W - 165, y, c, ' stroke-dasharray="4 3"' if style != "prog" else "", W - 160, y + 4, label))
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def reference(a, scene, d, tag, seed, secs):
    """A reference: rendered when missing; with --ref-extend T, one kept is resumed for T more seconds
    from its checkpoint (references can grow over several sessions)."""
    exr = os.path.join(d, "ref_%s.exr" % tag)
    ck = os.path.join(d, "ref_%s.ckpt" % tag)
    extend = os.path.exists(exr) and os.path.exists(ck) and a.ref_extend > 0
    if not os.path.exists(exr) or extend:
        t = a.ref_extend if extend else secs
        print("  reference %s: path tracer for %g s%s" % (tag, t, " more" if extend else ""), flush=True)
        run([a.cli, "render", scene, "--method", "pt", "--width", str(a.size), "--height", str(a.size),
             "--time", str(t), "--seed", str(seed), "--checkpoint", ck, "--checkpoint-interval", "60",
             "-o", exr, "--no-png", "-q"] + (["--resume"] if extend else []))
    return exr


def pt_curve(a, scene, d, ref):
    ck, exr, js = (os.path.join(d, "pt." + e) for e in ("ckpt", "exr", "json"))
    if os.path.exists(ck):
        os.remove(ck)
    curve, total, t = [], 0.0, a.pt_start
    while total < a.time:
        seg = min(t, a.time - total) if total > 0 else t
        run([a.cli, "render", scene, "--method", "pt", "--width", str(a.size), "--height", str(a.size),
             "--time", str(seg), "--seed", "7", "--checkpoint", ck, "--checkpoint-interval", "1e6", "--resume",
             "-o", exr, "--stats", js, "--no-png", "-q"])
        total += stats(js)["time"]["render"]
        m = compare(a.cli, exr, ref)
        curve.append((total, m["relmse"], m["mean_luminance_ratio"]))
        t = total  # doubling
    return curve


def many_light(a, scene, d, ref, method, extra, tag):
    exr, js = os.path.join(d, tag + ".exr"), os.path.join(d, tag + ".json")
    run([a.cli, "render", scene, "--method", method, "--width", str(a.size), "--height", str(a.size),
         "--lights", str(a.lights), "--seed", "7", "--reference", ref, "-o", exr, "--stats", js, "--no-png", "-q"]
        + extra)
    return stats(js)


def bench_scene(a, scene):
    name = scene.replace("builtin:", "").replace("/", "_").replace(".gltf", "")
    d = os.path.join(a.out, name)
    os.makedirs(d, exist_ok=True)
    print("%s (%dx%d, %g s per curve)" % (scene, a.size, a.size, a.time), flush=True)
    refA = reference(a, scene, d, "A", 101, a.ref_time)
    refB = reference(a, scene, d, "B", 202, a.ref_time)
    floor = compare(a.cli, refB, refA)["relmse"] / 2
    print("  reference floor (relMSE of A, from A against B): %.3g" % floor, flush=True)
    pt = pt_curve(a, scene, d, refA)
    result = {"scene": scene, "size": a.size, "time": a.time, "lights": a.lights, "spp": a.spp,
              "reference_floor": floor, "pt": pt, "methods": {}}
    series = [("pt", [(t, v) for t, v, _ in pt], "prog")]
    for m in a.methods:
        st = many_light(a, scene, d, refA, m, ["--time", str(a.time), "--spp", str(a.spp)], m + "_progressive")
        its = st["iterations"]["per_iteration"]
        curve = [(e["elapsed"], e["relmse"], e["mean_luminance_ratio"]) for e in its]
        singles = []
        for spp in a.single_spp:
            s = many_light(a, scene, d, refA, m, ["--iterations", "1", "--spp", str(spp)], "%s_single_%d" % (m, spp))
            singles.append((s["time"]["prepare"] + s["time"]["render"], s["error"]["relmse"],
                            s["error"]["mean_luminance_ratio"], spp))
        speed = {}
        for e in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4):
            tp, tm = first_time_at([(t, v) for t, v, _ in pt], e), first_time_at([(t, v) for t, v, _ in curve], e)
            if tp and tm:
                speed["%g" % e] = tp / tm
        r = {"iterations": len(its), "prepare_share": st["iterations"]["prepare_share"],
             "curve": curve, "single": singles,
             "slope": slope([(t, v) for t, v, _ in curve], a.time),
             "slope_floor_subtracted": slope([(t, v) for t, v, _ in curve], a.time, floor=floor),
             "single_slope": slope([(t, v) for t, v, _, _ in singles], max(t for t, _, _, _ in singles), 3.0),
             "mean_ratio_end": curve[-1][2], "relmse_end": curve[-1][1], "speedup_vs_pt": speed}
        result["methods"][m] = r
        series.append((m + " progressive", [(t, v) for t, v, _ in curve], "prog"))
        series.append((m + " one set", [(t, v) for t, v, _, _ in singles], "single"))
        fmt = lambda x: "-" if x is None else "%.2f" % x
        print("  %-9s %4d iterations, prepare %4.1f%%, slope %s (floor subtracted %s), one set %s; end relMSE %.3g, "
              "mean %.4f; one set at %d spp: relMSE %.3g mean %.4f; vs pt at equal error: %s"
              % (m, r["iterations"], 100 * r["prepare_share"], fmt(r["slope"]), fmt(r["slope_floor_subtracted"]),
                 fmt(r["single_slope"]), r["relmse_end"], r["mean_ratio_end"], singles[-1][3], singles[-1][1],
                 singles[-1][2], ", ".join("%s: %.1fx" % kv for kv in speed.items()) or "no common error"), flush=True)
    print("  pt        end relMSE %.3g, mean %.4f" % (pt[-1][1], pt[-1][2]), flush=True)
    with open(os.path.join(d, "curves.json"), "w") as f:
        json.dump(result, f, indent=1)
    svg(os.path.join(d, "relmse_vs_time.svg"), "relMSE against time: %s, %dx%d" % (scene, a.size, a.size), series, floor)
    return result


def sweep(a, scene):
    """Per-iteration settings at equal time: lights x spp, progressive vsl-cuts."""
    name = scene.replace("builtin:", "").replace("/", "_").replace(".gltf", "")
    d = os.path.join(a.out, name)
    os.makedirs(d, exist_ok=True)
    refA = reference(a, scene, d, "A", 101, a.ref_time)
    rows = []
    for lights in a.sweep_lights:
        for spp in a.sweep_spp:
            for mc in a.sweep_max_cut:
                a.lights = lights
                st = many_light(a, scene, d, refA, a.methods[0], ["--time", str(a.time), "--spp", str(spp),
                                                                   "--max-cut", str(mc)], "sweep")
                e = st["error"]
                rows.append((lights, spp, mc, st["iterations"]["count"], st["iterations"]["prepare_share"],
                             e["relmse"], e["mean_luminance_ratio"]))
                print("  lights %7d spp %2d max-cut %6d: %4d iterations, prepare %4.1f%%, relMSE %.4g, mean %.4f"
                      % (rows[-1][:4] + (100 * rows[-1][4],) + rows[-1][5:]), flush=True)
    with open(os.path.join(d, "sweep.json"), "w") as f:
        json.dump(rows, f, indent=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default="build/cli/vslcuts")
    ap.add_argument("--scenes", default="builtin:glossy_room,builtin:spot_room_patch,builtin:spot_room_wide")
    ap.add_argument("--methods", default="vsl-cuts,vpl-cuts,vsl-mrcs")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--time", type=float, default=300)
    ap.add_argument("--ref-time", type=float, default=1800)
    ap.add_argument("--ref-extend", type=float, default=0,
                    help="resume each kept reference from its checkpoint for this many more seconds")
    ap.add_argument("--pt-start", type=float, default=1.0)
    ap.add_argument("--lights", type=int, default=10000)
    ap.add_argument("--spp", type=int, default=1, help="samples per iteration")
    ap.add_argument("--single-spp", default="1,4,16,64")
    ap.add_argument("--out", default="build/bench_progressive")
    ap.add_argument("--sweep", default="", help="a scene: per-iteration settings instead of curves")
    ap.add_argument("--sweep-lights", default="3000,10000,30000")
    ap.add_argument("--sweep-spp", default="1,4")
    ap.add_argument("--sweep-max-cut", default="1000")
    a = ap.parse_args()
    a.methods = a.methods.split(",")
    a.single_spp = [int(s) for s in a.single_spp.split(",")]
    a.sweep_lights = [int(s) for s in a.sweep_lights.split(",")]
    a.sweep_spp = [int(s) for s in a.sweep_spp.split(",")]
    a.sweep_max_cut = [int(s) for s in a.sweep_max_cut.split(",")]
    if a.sweep:
        sweep(a, a.sweep)
        return
    summary = [bench_scene(a, s) for s in a.scenes.split(",")]
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()
