#!/usr/bin/env python3
"""--light-sampler auto against both fixed samplers at equal time (issue #27: the pilot's choice
within 1.15x of the better fixed sampler's relMSE).

    python3 bench/bench_light_sampler.py [--size 64] [--time 2] [--ref-time 20] [SCENES...]

For every scene (default: data/*.gltf, the built-ins' files, and data/stiff/*.gltf; scenes with fewer than two finite
emitters have nothing to choose and are skipped): a path-traced reference of --ref-time seconds
(the tree sampler, another seed), then the path tracer for --time seconds with power and with
tree; auto is whichever of them the pilot keeps (`vslcuts info`), so its figure is that run's.
Prints relMSE against the reference, and auto / the better fixed sampler."""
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*")
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--time", type=float, default=2.0)
    ap.add_argument("--ref-time", type=float, default=20.0)
    a = ap.parse_args()
    scenes = a.scenes or sorted(glob.glob(os.path.join(ROOT, "data", "*.gltf"))) + sorted(
        glob.glob(os.path.join(ROOT, "data", "stiff", "*.gltf")))
    print("| scene | emitters | auto keeps | relMSE power | relMSE tree | auto / better |")
    print("|---|---:|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="vslcuts-sampler-") as tmp:
        for scene in scenes:
            info = run(["info", scene]).stdout
            m = re.search(r"sampler\s+(\w+) \(auto: (\d+) finite emitter", info)
            if not m or int(m.group(2)) < 2:
                continue
            chosen, emitters = m.group(1), int(m.group(2))
            size = ["--width", str(a.size), "--height", str(a.size)]
            ref = os.path.join(tmp, "ref.exr")
            run(["render", scene, "--method", "pt", "--time", str(a.ref_time), "--light-sampler", "tree",
                 "--seed", "99", "-q", "--no-png", "-o", ref] + size)
            err = {}
            for s in ("power", "tree"):
                out = os.path.join(tmp, s + ".exr")
                run(["render", scene, "--method", "pt", "--time", str(a.time), "--light-sampler", s, "--seed", "1",
                     "-q", "--no-png", "-o", out] + size)
                err[s] = json.loads(run(["compare", out, ref, "--json"]).stdout)["relmse"]
            better = min(err.values())
            print("| %s | %d | %s | %.4g | %.4g | %.2f |" % (os.path.basename(scene), emitters, chosen, err["power"],
                                                            err["tree"], err[chosen] / better), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
