"""The Python module's overhead against the CLI for the same render (the target: at most 2% of
the render time at 256x256).

    PYTHONPATH=build/python python3 bench/bench_python.py [--size 256] [--repeats 3]

For each method: the CLI's own preparation + render time (its --stats, so neither the process
start nor the scene load counts) against the wall time of vslcuts.render() on a scene loaded
beforehand, each the best of --repeats; overhead = Python / CLI - 1. Also Python's wall time
against its own preparation + render (what the binding adds around the library: options, the
record, handing the arrays over)."""
import argparse
import json
import os
import subprocess
import tempfile
import time

import vslcuts

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cli", default=os.path.join(ROOT, "build", "cli", "vslcuts"))
    ap.add_argument("--scene", default="builtin:glossy_room")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--methods", default="pt,vsl-cuts,vsl-mrcs")
    a = ap.parse_args()
    cases = [("pt", {"spp": 16}), ("vsl-cuts", {"spp": 4, "lights": 30000}), ("vsl-mrcs", {"spp": 4, "lights": 30000})]
    cases = [c for c in cases if c[0] in a.methods.split(",")]
    scene = vslcuts.load_scene(a.scene)
    print("| method | CLI prepare + render, s | Python render(), s | overhead vs CLI | its prepare + render, s | "
          "Python around its own work |")
    print("|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for method, opts in cases:
            cli_best = py_best = inner_best = lib_best = float("inf")
            for _ in range(a.repeats):
                stats = os.path.join(tmp, "s.json")
                args = [a.cli, "render", a.scene, "--method", method, "--width", str(a.size), "--height", str(a.size),
                        "--seed", "1", "-q", "--no-png", "-o", os.path.join(tmp, "o.exr"), "--stats", stats]
                for k, v in opts.items():
                    args += ["--" + k.replace("_", "-"), str(v)]
                subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                with open(stats) as f:
                    t = json.load(f)["time"]
                cli_best = min(cli_best, t["prepare"] + t["render"])
                t0 = time.perf_counter()
                r = vslcuts.render(scene, method, width=a.size, height=a.size, seed=1, quiet=True, **opts)
                wall = time.perf_counter() - t0
                py_best = min(py_best, wall)
                lib = r.stats["time"]["prepare"] + r.stats["time"]["render"]
                lib_best = min(lib_best, lib)
                inner_best = min(inner_best, wall - lib)
            print("| %s | %.3f | %.3f | %+.1f%% | %.3f | %.1f ms |" % (method, cli_best, py_best,
                                                                     100 * (py_best / cli_best - 1), lib_best,
                                                                     1e3 * inner_best), flush=True)


if __name__ == "__main__":
    main()
