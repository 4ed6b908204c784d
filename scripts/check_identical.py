#!/usr/bin/env python3
"""Renders every method on every built-in scene with two vslcuts binaries and checks that the
images are bit for bit the same (a refactor must not change a pixel).

  scripts/check_identical.py OLD_VSLCUTS NEW_VSLCUTS [--size 24] [--spp 2] [--extra "ARGS"]

OLD is usually a build of the last commit (git worktree add /tmp/ref HEAD; cmake ...). The
renders are small (24x24, 2 spp, 2,000 lights, 1 iteration) and run one at a time; the script
prints each pair that differs and exits 1 if any does. --extra adds options to both runs (e.g.
"--sampler independent" where the new binary's default changed)."""
import argparse
import json
import os
import subprocess
import sys
import tempfile


def run(binary, scene, method, out, args):
    cmd = [binary, "render", "builtin:" + scene, "--method", method, "-o", out, "--no-png", "-q",
           "--width", str(args.size), "--height", str(args.size), "--spp", str(args.spp), "--seed", "3",
           "--threads", "2"] + (["--lights", "2000", "--iterations", "1"] if method not in ("pt", "auto") else [])
    if method == "auto":
        cmd += ["--iterations", "2"]
    cmd += args.extra.split()
    r = subprocess.run(cmd, capture_output=True, text=True)
    return r.returncode == 0, r.stderr.strip()


def identical(binary, a, b):
    """The colour of a and b the same in every pixel: compare's RMSE (a sum of squared float
    differences in double, so any difference is > 0) is exactly 0. The headers may differ (a new
    parameter recorded)."""
    r = subprocess.run([binary, "compare", a, b, "--json"], capture_output=True, text=True)
    return r.returncode == 0 and json.loads(r.stdout)["rmse"] == 0.0


def methods(binary):
    r = subprocess.run([binary, "info", "builtin:cornell_box"], capture_output=True, text=True, check=True)
    names, scenes = [], []
    for line in r.stdout.splitlines():
        parts = line.split()
        if line.startswith("  ") and parts and not parts[0].startswith("("):
            names.append(parts[0])
        if line.startswith("built-in"):
            scenes = parts[1:]
    return ["pt"] + names, scenes


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--size", type=int, default=24)
    ap.add_argument("--spp", type=int, default=2)
    ap.add_argument("--extra", default="")
    ap.add_argument("--scenes", default="", help="comma-separated built-ins (default: all)")
    args = ap.parse_args()
    names, scenes = methods(args.new)
    if args.scenes:
        scenes = args.scenes.split(",")
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            for m in names:
                a, b = os.path.join(tmp, "a.exr"), os.path.join(tmp, "b.exr")
                oka, ea = run(args.old, scene, m, a, args)
                okb, eb = run(args.new, scene, m, b, args)
                same = oka and okb and identical(args.new, a, b)
                if not same:
                    bad += 1
                    print(f"DIFFERS {scene} {m}: {ea or ''} {eb or ''}".rstrip(), flush=True)
                else:
                    print(f"same    {scene} {m}", flush=True)
    print(f"{bad} of {len(scenes) * len(names)} renders differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
