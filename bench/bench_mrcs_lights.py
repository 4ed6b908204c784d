#!/usr/bin/env python3
"""MRCS at a fixed cluster count as the light count grows: vsl-mrcs against the VSL brute force on
the same light set and camera samples (a pair's random numbers are keyed by its shading point and
light, so what differs is the clustering and the representatives' own noise), with the cluster's
sphere on each representative (the default) and with its own k-NN sphere.

    python3 bench/bench_mrcs_lights.py [--scenes builtin:glossy_room,...] [--lights 10000,100000]
                                       [--clusters 300] [--size 32] [--spp 4] [--seeds 2]

Prints one row per scene, light count and sphere choice: relMSE against brute force and the
mean ratio, averaged over the seeds. An accuracy figure, not a speed one (brute force at 10^5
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", default="builtin:glossy_room,builtin:cornell_glossy,builtin:spot_room_patch")
    ap.add_argument("--lights", default="10000,100000")
    ap.add_argument("--clusters", type=int, default=300)
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=2)
    a = ap.parse_args()
    print("| scene | lights | cluster spheres: relMSE vs brute, mean | own spheres: relMSE, mean |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="vslcuts-mrcs-") as tmp:
        for scene in a.scenes.split(","):
            for n in [int(x) for x in a.lights.split(",")]:
                acc = {True: [0.0, 0.0], False: [0.0, 0.0]}
                for seed in range(1, a.seeds + 1):
                    ref = os.path.join(tmp, "brute.exr")
                    render(ref, scene, "vsl", n, seed, a)
                    for spheres in (True, False):
                        out = os.path.join(tmp, "mrcs.exr")
                        render(out, scene, "vsl-mrcs", n, seed, a,
                               ["--clusters", str(a.clusters), "--cluster-spheres", str(spheres).lower()])
                        m = compare(out, ref)
                        acc[spheres][0] += m["relmse"] / a.seeds
                        acc[spheres][1] += m["mean_luminance_ratio"] / a.seeds
                print("| %s | %d | %.4f, %.3f | %.4f, %.3f |" % (scene, n, acc[True][0], acc[True][1], acc[False][0],
                                                                  acc[False][1]), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
