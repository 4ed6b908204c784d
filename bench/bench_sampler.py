#!/usr/bin/env python3
"""Two values of a render option against each other for the path tracer: by default Sobol
against independent samples (`--sampler`) at equal sample counts; with --option and --times,
any option at equal time (e.g. `--option=--triangle-sampling --values area,solid-angle`).

    python3 bench/bench_sampler.py [--size 32] [--spps 1,16,256,4096] [--method pt] [SCENES...]
    python3 bench/bench_sampler.py --option=--triangle-sampling --values area,solid-angle --times 2,8 [SCENES...]
    python3 bench/bench_sampler.py --binaries OLD_VSLCUTS,NEW_VSLCUTS --times 4 [SCENES...]

With --binaries the two sides are two builds with the same options (a change with no option
of its own, e.g. a new default, against the commit before it); the reference is the second's.

For every scene (default: data/*.gltf) and sample count N, pairs of renders per sampler with
two seeds each; the noise of one render is the mean over pixels of (a - b)^2 / (ref^2 + 0.01) / 2
(two independent unbiased images: the expected squared difference is twice one's variance),
with ref the largest count's Sobol render, used only to scale each pixel's error as relMSE
does. Each count averages 256 / N pairs (2 to 32), since a pixel on an emitter's edge decides
the metric there. Prints that noise per sampler and their ratio, independent / sobol (> 1:
Sobol is better); the points cost next to nothing, so equal samples is equal time. With
--times each render gets that many seconds (--time), and the ratio is of noise x seconds. Needs numpy
and the vslcuts module (build/python), i.e. the interpreter the build found."""
import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

sys.path.insert(0, os.path.join(ROOT, "build", "python"))

CLI = os.environ.get("VSLCUTS_CLI", os.path.join(ROOT, "build", "cli", "vslcuts"))


def render(scene, out, value, budget, seed, args, option=None):
    """budget: samples per pixel, or seconds with --times; returns the render's seconds. With
    --binaries, value is the binary."""
    amount = ["--time", str(budget)] if args.times else ["--spp", str(budget)]
    cli, chosen = (value, []) if args.binaries and option is None else (CLI, [option or args.option, value])
    r = subprocess.run([cli, "render", scene, "--method", args.method, "-o", out, "--no-png", "--width",
                        str(args.size), "--height", str(args.size), "--seed", str(seed), "--stats", out + ".json"] +
                       chosen + amount + args.extra.split(), check=True, capture_output=True)
    with open(out + ".json") as f:
        return json.load(f)["time"]["render"]


def luminance(path):
    import numpy as np
    import vslcuts
    c = np.asarray(vslcuts.read_exr(path), dtype=np.float64)
    return 0.2126 * c[..., 0] + 0.7152 * c[..., 1] + 0.0722 * c[..., 2]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="*")
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--spps", default="1,16,256,4096")
    ap.add_argument("--times", default="", help="seconds per render (equal time) instead of --spps")
    ap.add_argument("--option", default="--sampler")
    ap.add_argument("--values", default="independent,sobol")
    ap.add_argument("--method", default="pt")
    ap.add_argument("--extra", default="", help="more render options for every run")
    ap.add_argument("--json", help="write the rows here")
    ap.add_argument("--binaries", default="", help="OLD,NEW: two vslcuts builds instead of two option values")
    args = ap.parse_args()
    global CLI
    if args.binaries:
        args.values = args.binaries
        CLI = args.binaries.split(",")[1]
    scenes = args.scenes or sorted(glob.glob(os.path.join(ROOT, "data", "*.gltf")))
    budgets = [float(t) for t in args.times.split(",")] if args.times else [int(s) for s in args.spps.split(",")]
    va, vb = args.values.split(",")
    label = {v: (os.path.basename(os.path.dirname(os.path.dirname(v))) or v)[-12:] if args.binaries else v
             for v in (va, vb)}
    print(f"{'scene':18} {'time' if args.times else 'spp':>5} {label[va]:>12} {label[vb]:>12} {'ratio':>7}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            name = os.path.splitext(os.path.basename(scene))[0]
            ref = os.path.join(tmp, "ref.exr")
            render(scene, ref, "sobol", 4096, 999, argparse.Namespace(**{**vars(args), "times": ""}), "--sampler")
            lr = luminance(ref)
            for budget in budgets:
                noise, secs = {}, {}
                pairs = 2 if args.times else max(2, min(32, 256 // int(budget)))
                for value in (va, vb):
                    total, seconds = 0.0, 0.0
                    for p in range(pairs):
                        a, b = os.path.join(tmp, "a.exr"), os.path.join(tmp, "b.exr")
                        seconds += render(scene, a, value, budget, 1 + 2 * p, args)
                        seconds += render(scene, b, value, budget, 2 + 2 * p, args)
                        total += float(((luminance(a) - luminance(b)) ** 2 / (lr * lr + 1e-2)).mean()) / 2
                    noise[value], secs[value] = total / pairs, seconds / (2 * pairs)
                # Equal time: noise x seconds (a render's noise falls as 1 / time); equal samples: noise.
                cost = {v: noise[v] * (secs[v] if args.times else 1) for v in (va, vb)}
                ratio = cost[va] / cost[vb] if cost[vb] > 0 else float("inf")
                rows.append({"scene": name, "budget": budget, va: noise[va], vb: noise[vb], "seconds": secs,
                             "ratio": ratio, "pairs": pairs})
                print(f"{name:18} {budget:5g} {noise[va]:12.4g} {noise[vb]:12.4g} {ratio:7.2f}", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
