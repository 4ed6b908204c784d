#!/usr/bin/env python3
"""Cost of every method against the number of real emitters.

Generates the hall (data/generate_many_lights.py) with each --counts number of emissive quads
(twice as many emissive triangles) and renders it with every method at the same settings
(--size, --spp, --lights virtual lights), reading the times from --stats. Prints, per method,
the time from loading to the written image (load + light tracing + tree + render) and the
render alone, and the exponent b of time ~ count^b between the smallest and largest count:
b < 1 is sublinear. The scene's own load (parsing the glTF, building the BVH) grows with the
geometry, not with the light machinery, so `prepare + render` is given as well.

    python3 bench/bench_emitter_scaling.py                       # 10^3, 10^4, 10^5 quads
    python3 bench/bench_emitter_scaling.py --counts 1000,100000  # quicker
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile



def run(cli, scene, method, a, tmp):
    st = os.path.join(tmp, "%s.json" % method)
    cmd = [cli, "render", scene, "--method", method, "--width", str(a.size), "--height", str(a.size),
           "--spp", str(a.spp), "--seed", "3", "-q", "--no-png", "-o", os.path.join(tmp, "out.exr"),
           "--stats", st]
    if method != "pt":
        cmd += ["--lights", str(a.lights)]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("bench_emitter_scaling: failed: %s\n%s" % (" ".join(cmd), r.stdout))
    j = json.load(open(st))
    t = j["time"]
    return t["load"], t["prepare"], t["render"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default="build/cli/vslcuts")
    ap.add_argument("--counts", default="1000,10000,100000")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--lights", type=int, default=10000, help="virtual lights of the many-light methods")
    ap.add_argument("--scenes", default=os.path.join(tempfile.gettempdir(), "vslcuts_bench_scenes"))
    a = ap.parse_args()
    # Every registered method (the registry's rows, `vslcuts info --methods`).
    METHODS = [m["name"] for m in json.loads(subprocess.run([a.cli, "info", "--methods"], check=True,
                                                            stdout=subprocess.PIPE, text=True).stdout)]
    here = os.path.dirname(os.path.abspath(__file__))
    counts = [int(c) for c in a.counts.split(",")]
    tmp = tempfile.mkdtemp(prefix="bench_emitter_scaling_")
    times = {m: [] for m in METHODS}
    for n in counts:
        subprocess.run([sys.executable, os.path.join(here, "..", "data", "generate_many_lights.py"), "hall",
                        "--count", str(n), "--out", a.scenes], check=True, stdout=subprocess.DEVNULL)
        scene = os.path.join(a.scenes, "hall_%d.gltf" % n)
        for m in METHODS:
            times[m].append(run(a.cli, scene, m, a, tmp))
    print("Hall, %dx%d, %d spp, %d virtual lights; seconds (load + prepare + render | prepare + render)\n"
          % (a.size, a.size, a.spp, a.lights))
    print("| method | " + " | ".join("%d quads" % n for n in counts) + " | exponent b (prepare + render) |")
    print("|---|" + "---:|" * (len(counts) + 1))
    for m in METHODS:
        cells = ["%.2f \\| %.2f" % (l + p + r, p + r) for (l, p, r) in times[m]]
        first, last = times[m][0], times[m][-1]
        b = math.log((last[1] + last[2]) / (first[1] + first[2])) / math.log(counts[-1] / counts[0])
        print("| %s | %s | %.2f |" % (m, " | ".join(cells), b))


if __name__ == "__main__":
    main()
