#!/usr/bin/env python3
"""MRCS at a fixed cluster count as the light count grows: vsl-mrcs against the VSL brute force on
the same light set and camera samples (a pair's random numbers are keyed by its shading point and
light, so what differs is the clustering and the representatives' own noise), in three variants:
the default (the near field evaluated member by member, the cluster's spread as the
representative's sphere beyond it), the near field with the representatives' own spheres, and the
paper's MRCS (the representative alone, its own k-NN sphere).

    python3 bench/bench_mrcs_lights.py [--scenes builtin:glossy_room,...] [--lights 10000,100000]
                                       [--clusters 300] [--size 32] [--spp 4] [--seeds 2]

Prints one row per scene and light count: per variant, relMSE against brute force, the mean ratio
and the render's pairs per pixel, averaged over the seeds. An accuracy figure, not a speed one (brute force at 10^5
VSLs is a minute per seed at 32x32)."""
import argparse
import json
import os
import subprocess
import sys
import tempfile

CLI = os.environ.get("VSLCUTS_CLI", os.path.join(os.path.dirname(__file__), "..", "build", "cli", "vslcuts"))


def render(out, scene, method, lights, seed, a, extra=()):
    subprocess.run([CLI, "render", scene, "--method", method, "--width", str(a.size), "--height", str(a.size),
                    "--spp", str(a.spp), "--lights", str(lights), "--seed", str(seed), "-q", "-o", out] + list(extra),
                   check=True, capture_output=True)


def compare(test, ref):
    r = subprocess.run([CLI, "compare", test, ref, "--json"], check=True, capture_output=True, text=True)
    return json.loads(r.stdout)


def pairs_per_pixel(stats):
    """Light-point pairs per pixel, over all its samples (`--stats` pairs_per_pixel)."""
    return stats["pairs_per_pixel"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", default="builtin:glossy_room,builtin:cornell_glossy,builtin:spot_room_patch")
    ap.add_argument("--lights", default="10000,100000")
    ap.add_argument("--clusters", type=int, default=300)
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=2)
    a = ap.parse_args()
    variants = [("near field, cluster spheres", []),
                ("near field, own spheres", ["--cluster-spheres", "false"]),
                ("paper (own spheres)", ["--near-field", "0", "--cluster-spheres", "false"])]
    print("| scene | lights | " + " | ".join(v[0] + ": relMSE vs brute, mean, pairs/px" for v in variants) + " |")
    print("|---|---|" + "---|" * len(variants))
    with tempfile.TemporaryDirectory(prefix="vslcuts-mrcs-") as tmp:
        for scene in a.scenes.split(","):
            for n in [int(x) for x in a.lights.split(",")]:
                acc = [[0.0, 0.0, 0.0] for _ in variants]
                for seed in range(1, a.seeds + 1):
                    ref = os.path.join(tmp, "brute.exr")
                    render(ref, scene, "vsl", n, seed, a)
                    for v, (_, extra) in enumerate(variants):
                        out = os.path.join(tmp, "mrcs.exr")
                        stats = os.path.join(tmp, "mrcs.json")
                        render(out, scene, "vsl-mrcs", n, seed, a,
                               ["--clusters", str(a.clusters), "--stats", stats] + extra)
                        m = compare(out, ref)
                        with open(stats) as f:
                            st = json.load(f)
                        acc[v][0] += m["relmse"] / a.seeds
                        acc[v][1] += m["mean_luminance_ratio"] / a.seeds
                        acc[v][2] += pairs_per_pixel(st) / a.seeds
                print("| %s | %d | " % (scene, n) + " | ".join("%.4f, %.3f, %.0f" % tuple(x) for x in acc) + " |",
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
