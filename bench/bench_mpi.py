#!/usr/bin/env python3
"""Distributed rendering on this machine and a model for more ranks.

1. Parallel efficiency: the glossy room (vsl-cuts, --lights L, SIZE^2, 4 spp) as 1 rank x 2 threads
   and as 2 ranks x 1 thread (mpirun), best of --repeat runs each; efficiency = T(1x2) / T(2x1),
   for the render alone and for load + preparation + render (the times in each run's --stats).
   The two images are compared byte for byte.
2. Bytes exchanged per rank for --bytes-lights virtual lights (2 ranks, a tiny image).
3. A model of the speed-up on N ranks (each a 2-thread machine like this one) from the phases of the
   1-rank run: light tracing and the render divide by N; the k-NN radii and the light tree are built
   on every rank (not divided); the all-gather of the light set and the tiles' round trips through
   rank 0 cost bytes / bandwidth + latency per message on an assumed network (--bandwidth, --latency).

Run from the repository after `VSLCUTS_MPI=1 scripts/build.sh`:
    python3 bench/bench_mpi.py
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile


def run(cmd, env):
    r = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("bench_mpi: failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), r.stdout))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default="build/cli/vslcuts")
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--scene", default="builtin:glossy_room")
    ap.add_argument("--lights", type=int, default=100000)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--bytes-lights", type=int, default=1000000)
    ap.add_argument("--model-size", type=int, default=512, help="image size of the model's second column")
    ap.add_argument("--bandwidth", type=float, default=1.25e9, help="model network, bytes/s (10 GbE)")
    ap.add_argument("--latency", type=float, default=20e-6, help="model network, seconds per message")
    a = ap.parse_args()
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    tmp = tempfile.mkdtemp(prefix="bench_mpi_")
    base = [a.cli, "render", a.scene, "--method", "vsl-cuts", "--lights", str(a.lights), "--width", str(a.size),
            "--height", str(a.size), "--spp", "4", "-q", "--no-png"]
    mpi2 = [a.mpiexec, "--oversubscribe", "-n", "2"]

    def timed(prefix, threads, tag):
        best = None
        for k in range(a.repeat):
            out, st = "%s/%s.exr" % (tmp, tag), "%s/%s_%d.json" % (tmp, tag, k)
            run(prefix + base + ["--threads", str(threads), "-o", out, "--stats", st], env)
            j = json.load(open(st))
            t = j["time"]
            total = t["load"] + t["prepare"] + t["render"]
            if best is None or total < best[0]:
                best = (total, t["render"], j)
        return best

    one = timed([], 2, "one")
    two = timed(mpi2, 1, "two")
    same = open(tmp + "/one.exr", "rb").read() == open(tmp + "/two.exr", "rb").read()
    print("machine: %s, %d cores" % (os.uname().nodename, os.cpu_count()))
    print("scene %s, vsl-cuts, %d lights, %dx%d, 4 spp" % (a.scene, a.lights, a.size, a.size))
    print("%-22s %10s %10s" % ("", "total s", "render s"))
    print("%-22s %10.3f %10.3f" % ("1 rank x 2 threads", one[0], one[1]))
    print("%-22s %10.3f %10.3f" % ("2 ranks x 1 thread", two[0], two[1]))
    print("efficiency (1x2 / 2x1): total %.3f, render %.3f; images identical: %s" %
          (one[0] / two[0], one[1] / two[1], same))
    for r in two[2]["mpi"]["per_rank"]:
        print("  rank %d: %d tile passes, prepare %.3f s, render busy %.3f s, sent %.0f kB (prepare) + %.0f kB (render)" %
              (r["rank"], r["tiles"], r["time_prepare"], r["time_render_busy"], r["bytes_sent_prepare"] / 1e3,
               r["bytes_sent_render"] / 1e3))

    # Bytes at 10^6 lights.
    st = tmp + "/bytes.json"
    run(mpi2 + [a.cli, "render", a.scene, "--method", "vsl-cuts", "--lights", str(a.bytes_lights), "--width", "32",
                "--height", "32", "--spp", "1", "-q", "--no-png", "--threads", "1", "-o", tmp + "/bytes.exr",
                "--stats", st], env)
    jb = json.load(open(st))
    nl = jb["many_light"]["lights"]
    light_bytes = sum(r["bytes_sent_prepare"] for r in jb["mpi"]["per_rank"])  # each share sent to 1 other rank
    print("%d lights, 2 ranks: %.1f MB sent per rank for the light set (%.0f bytes per light), %.1f kB per rank "
          "for 32x32 tiles" % (nl, light_bytes / 2 / 1e6, light_bytes / nl,
                               sum(r["bytes_sent_render"] for r in jb["mpi"]["per_rank"]) / 2 / 1e3))

    # The model, from the 1-rank phases (per rank: this machine's 2 threads).
    j = one[2]
    ml = j["many_light"]
    t_load, t_render = j["time"]["load"], j["time"]["render"]
    t_trace, t_knn = ml["time_generation"], ml.get("time_knn", 0.0)
    t_tree = ml.get("tree", {}).get("time_build", 0.0)
    t_other = max(0.0, j["time"]["prepare"] - t_trace - t_knn - t_tree)
    per_light = light_bytes / nl
    set_bytes = per_light * ml["lights"]
    batches = math.ceil(ml["light_paths"] / 4096)
    tiles = math.ceil(a.size / 16) ** 2 * 1  # 4 spp: one pass
    tile_bytes = 16 * 16 * 24  # colour sums, each way
    t1 = t_load + t_trace + t_knn + t_tree + t_other + t_render
    print("model (network %.2g B/s, %.0f us per message), phases of the 1-rank run: load %.3f, light tracing %.3f, "
          "k-NN %.3f, tree %.3f, other preparation %.3f, render %.3f s" %
          (a.bandwidth, a.latency * 1e6, t_load, t_trace, t_knn, t_tree, t_other, t_render))
    # The same at --model-size (render and tiles scaled by the pixel count).
    scale = (a.model_size / a.size) ** 2
    t1big = t1 - t_render + t_render * scale
    print("%6s %10s %10s %10s %10s %9s %14s" % ("ranks", "trace s", "gather s", "render s", "total s", "speed-up",
                                                 "at %d^2" % a.model_size))
    for n in (1, 2, 8, 32, 128):
        gather = 0.0 if n == 1 else set_bytes * (n - 1) / n / a.bandwidth + batches * math.log2(n) * a.latency
        def reduce(k):
            return 0.0 if n == 1 else (2 * k * tiles * tile_bytes * (n - 1) / n) / a.bandwidth + 2 * k * tiles * a.latency
        fixed = t_load + t_trace / n + gather + t_knn + t_tree + t_other
        total = fixed + t_render / n + reduce(1)
        big = fixed + t_render * scale / n + reduce(scale)
        print("%6d %10.3f %10.3f %10.3f %10.3f %9.2f %14.2f" %
              (n, t_trace / n, gather, t_render / n + reduce(1), total, t1 / total, t1big / big))


if __name__ == "__main__":
    main()
