#!/usr/bin/env python3
"""Automatic choices against the fixed ones at equal time (the target: each `auto` within 1.15x of
the better fixed choice's relMSE).

    python3 bench/bench_light_sampler.py [--size 64] [--time 2] [--ref-time 20] [SCENES...]
    python3 bench/bench_light_sampler.py --choice direct [--time 8] [--ref-time 40] [SCENES...]

For every scene (default: data/*.gltf, the built-ins' files, and data/stiff/*.gltf): a
path-traced reference of --ref-time seconds (the tree sampler, another seed), then

- `--choice sampler` (the default): the path tracer for --time seconds with `--light-sampler`
  power and tree; scenes with fewer than two finite emitters have nothing to choose and are
  skipped;
- `--choice direct`: progressive vsl-cuts (`--time` on a many-light method: new light sets until
  the time is up) with `--direct sample` and `--direct cut`;

For the sampler, auto is whichever of the two the renderer keeps (`vslcuts info`: its pilot is
deterministic), so its figure is that run's; for the direct light, auto is a third run at the
default, its choice read from its --stats. Prints relMSE against the reference, and auto / the
better fixed choice."""
import argparse
import glob
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = os.environ.get("VSLCUTS_CLI", os.path.join(ROOT, "build", "cli", "vslcuts"))


def run(args):
    return subprocess.run([CLI] + args, check=True, capture_output=True, text=True)


# Per --choice: the method, the option, its two fixed values, and what `vslcuts info` says auto keeps
# (None: nothing to choose on this scene).
def sampler_choice(info):
    m = re.search(r"sampler\s+(\w+) \(auto: (\d+) finite emitter", info)
    if not m or int(m.group(2)) < 2:
        return None, 0
    return m.group(1), int(m.group(2))


def direct_choice(info, method="vsl-cuts"):
    m = re.search(r"^lights\s+(\d+) emissive triangles, (\d+) punctual", info, re.M)
    line = re.search(r"^\s+%s\s+(.*)$" % re.escape(method), info, re.M)
    if not m or not line:
        return None, 0
    on = line.group(1).split("; off:")[0]
    return ("cut" if "direct_in_cut" in on else "sample"), int(m.group(1)) + int(m.group(2))


CHOICES = {"sampler": ("pt", "--light-sampler", ("power", "tree"), sampler_choice),
           "direct": ("vsl-cuts", "--direct", ("sample", "cut"), direct_choice)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*")
    ap.add_argument("--choice", choices=sorted(CHOICES), default="sampler")
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--time", type=float, default=2.0)
    ap.add_argument("--ref-time", type=float, default=20.0)
    ap.add_argument("--method", help="--choice direct: the cut method (default vsl-cuts)")
    a = ap.parse_args()
    method, option, values, chosen_by = CHOICES[a.choice]
    if a.method and a.choice == "direct":
        method = a.method
    scenes = a.scenes or sorted(glob.glob(os.path.join(ROOT, "data", "*.gltf"))) + sorted(
        glob.glob(os.path.join(ROOT, "data", "stiff", "*.gltf")))
    print("| scene | emitters | auto keeps | relMSE %s | relMSE %s | auto / better |" % values)
    print("|---|---:|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="vslcuts-auto-") as tmp:
        for scene in scenes:
            info = run(["info", scene]).stdout
            chosen, emitters = chosen_by(info, method) if a.choice == "direct" else chosen_by(info)
            if chosen is None:
                continue
            size = ["--width", str(a.size), "--height", str(a.size)]
            ref = os.path.join(tmp, "ref.exr")
            run(["render", scene, "--method", "pt", "--time", str(a.ref_time), "--light-sampler", "tree",
                 "--seed", "99", "-q", "--no-png", "-o", ref] + size)
            err = {}
            runs = list(values) + (["auto"] if a.choice == "direct" else [])
            for v in runs:
                out, st = os.path.join(tmp, v + ".exr"), os.path.join(tmp, v + ".json")
                run(["render", scene, "--method", method, "--time", str(a.time), option, v, "--seed", "1",
                     "-q", "--no-png", "-o", out, "--stats", st] + size)
                err[v] = json.loads(run(["compare", out, ref, "--json"]).stdout)["relmse"]
                if v == "auto":
                    with open(st) as f:
                        plan = {s["stage"]: s["on"] for s in json.load(f)["plan"]}
                    chosen = "cut" if plan.get("direct_in_cut") else "sample"
            better = min(err[v] for v in values)
            print("| %s | %d | %s | %.4g | %.4g | %.2f |" % (os.path.basename(scene), emitters, chosen, err[values[0]],
                                                            err[values[1]], err.get("auto", err[chosen]) / better),
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
