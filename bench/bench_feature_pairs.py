#!/usr/bin/env python3
"""What a scene pays for a feature it does not use: pairs of scenes that differ in one feature,
rendered with the same method, seed and samples, timed in one run.

    python3 bench/bench_feature_pairs.py [--size 128] [--repeats 3] [--methods pt,vsl-cuts]

The scenes are generated here with data/generate_scenes.py's builder (nothing is committed): a
room with a glossy floor, a metal box and 8 emissive ceiling triangles, and its variants:
- masked: one small MASK quad (a leaf, alpha 0.8 over a cutoff of 0.5, so it changes nothing
  that is seen but its own pixels) standing in a corner: the alpha filter's geometry;
- textured: the floor's base colour through a 1x1 white texture (the same image);
- 9 emitters: the same light power over 9 triangles instead of 8 (the count at which the
  light sampler's old rule switched to the tree; the pilot decides now, and the plan column
  says which it kept);
- black environment: a black environment map (`--env`, all zero);
- mirror box: the metal box at roughness 0, rendered with `--delta-paths false` and `true` (not
  an unused feature: what tracing a receiver's ray on through a mirror costs);
and, on the built-in diffuse Cornell box, vsl-cuts against vpl-cuts (the same image up to the
VSL blur: what the VSL machinery costs where nothing is glossy).

Each figure is the best of --repeats of the CLI's own prepare + render seconds (its --stats),
interleaved; the cost is variant / base - 1. Target: at most 2% where the feature is absent or
present but unseen. The MPI pair needs a second build: with --plain-cli PATH (a vslcuts built
with -DVSLCUTS_MPI=OFF) the base room is rendered by that binary and by this one (built with MPI,
run alone, without mpirun), both as prepare + render and as the process's wall time (which
holds MPI's start-up)."""
import argparse
import base64
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "data"))
import generate_scenes as gs  # noqa: E402

CLI = os.environ.get("VSLCUTS_CLI", os.path.join(ROOT, "build", "cli", "vslcuts"))


def room(panels, masked=False, mirror=False):
    b = gs.GltfBuilder("feature_pair_room")
    X0, X1, Y0, Y1, Z0, Z1 = -2.5, 2.5, 0.0, 2.6, -2.5, 2.5
    mats = {"floor": b.material(gs.dielectric("floor", (0.45, 0.35, 0.25), 0.2)),
            "wall": b.material(gs.lambert("wall", (0.65, 0.65, 0.65))),
            "ceiling": b.material(gs.lambert("ceiling", (0.8, 0.8, 0.8)))}
    gs.room_shell(b, mats, (X0, Y0, Z0), (X1, Y1, Z1), cell=0.5)
    md = gs.MeshData()
    gs.box(md, (-0.8, 0.0, -1.0), (0.4, 0.8, 0.2), skip=("-y",))
    b.add_mesh_node("box", [(md, b.material(gs.metal("box_metal", [0.8, 0.8, 0.8], 0.0 if mirror else 0.25)))])
    # Emitters: triangular panels in a row across the ceiling (each triangle one emitter, as the
    # light sampler counts them), their total power fixed: radiance x area constant.
    total_area, n = 0.6, panels
    w = (2 * total_area / n) ** 0.5  # a right triangle of legs w: area w^2 / 2
    md = gs.MeshData()
    for i in range(n):
        x = -2.0 + 4.0 * (i + 0.5) / n
        y = Y1 - 0.002
        gs.triangle(md, (x - w / 2, y, -w / 2), (x + w / 2, y, -w / 2), (x - w / 2, y, w / 2), (0.0, -1.0, 0.0))
    b.add_mesh_node("panels", [(md, b.material(gs.emitter("panel", (8.0, 8.0, 7.3))))])
    if masked:
        leaf = gs.lambert("leaf", (0.2, 0.5, 0.1))
        leaf["alphaMode"] = "MASK"
        leaf["alphaCutoff"] = 0.5
        leaf["pbrMetallicRoughness"]["baseColorFactor"][3] = 0.8
        md = gs.MeshData()
        gs.quad(md, [(2.3, 0.0, 2.0), (2.45, 0.0, 2.0), (2.45, 0.3, 2.0), (2.3, 0.3, 2.0)], (0.0, 0.0, 1.0))
        b.add_mesh_node("leaf", [(md, b.material(leaf))])
    b.add_camera("camera", (0.0, 1.4, 2.3), gs.look_rotation(0.0, -12.0), 1.1)
    return b.to_dict()


def png_1x1_white():
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    raw = b"\x00\xff\xff\xff\xff"
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 6, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def textured(doc):
    # The floor's primitives get zero texture coordinates (a second buffer) and its material a
    # 1x1 white base colour texture: the same image, through the texture path.
    floor = next(i for i, m in enumerate(doc["materials"]) if m["name"] == "floor")
    uv = bytearray()
    for mesh in doc["meshes"]:
        for p in mesh["primitives"]:
            if p["material"] != floor:
                continue
            count = doc["accessors"][p["attributes"]["POSITION"]]["count"]
            doc["bufferViews"].append({"buffer": 1, "byteOffset": len(uv), "byteLength": 8 * count})
            doc["accessors"].append({"bufferView": len(doc["bufferViews"]) - 1, "componentType": gs.FLOAT,
                                     "count": count, "type": "VEC2"})
            p["attributes"]["TEXCOORD_0"] = len(doc["accessors"]) - 1
            uv.extend(b"\x00" * (8 * count))
    doc["buffers"].append({"byteLength": len(uv), "uri": gs.DATA_URI_PREFIX + base64.b64encode(bytes(uv)).decode()})
    doc["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(png_1x1_white()).decode()}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][floor]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    return doc


def black_env(path):
    try:
        import numpy as np
        import vslcuts
    except ImportError:
        return None
    vslcuts.write_exr(path, np.zeros((8, 16, 3), np.float32))
    return path


def timed(scene, method, a, tmp, extra=(), cli=CLI, wall=None):
    stats = os.path.join(tmp, "s.json")
    args = [cli, "render", scene, "--method", method, "--width", str(a.size), "--height", str(a.size),
            "--spp", str(a.spp), "--lights", str(a.lights), "--seed", "1", "-q", "--no-png",
            "-o", os.path.join(tmp, "o.exr"), "--stats", stats] + list(extra)
    start = time.monotonic()
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if wall is not None:
        wall.append(time.monotonic() - start)
    with open(stats) as f:
        st = json.load(f)
    return st["time"]["prepare"] + st["time"]["render"], st


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--lights", type=int, default=10000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--methods", default="pt,vsl-cuts")
    ap.add_argument("--plain-cli", help="a vslcuts built without MPI: adds the MPI pair")
    ap.add_argument("--only", help="only the scene pairs whose label holds this text (and no Cornell or MPI pair)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="vslcuts-pairs-") as tmp:
        def write(name, doc):
            path = os.path.join(tmp, name + ".gltf")
            with open(path, "w") as f:
                json.dump(doc, f)
            return path
        base = write("base", room(8))
        pairs = [("opaque -> one masked leaf", base, write("masked", room(8, masked=True)), ()),
                 ("untextured -> textured floor (1x1 white)", base, write("textured", textured(room(8))), ()),
                 ("8 -> 9 emitters (same power)", base, write("nine", room(9)), ())]
        env = black_env(os.path.join(tmp, "black.exr"))
        if env:
            pairs.append(("no environment -> a black environment map", base, base, ("--env", env)))
        # Not an unused feature: what the light seen through a perfect mirror (the metal box at
        # roughness 0) costs the many-light methods (the path tracer does not read the option).
        mirror = write("mirror", room(8, mirror=True))
        pairs.append(("mirror box: --delta-paths false -> true", mirror, mirror, ("--delta-paths", "true"),
                      ("--delta-paths", "false")))
        print("| pair | method | without, s | with, s | cost | plan of the variant |")
        print("|---|---|---:|---:|---:|---|")
        if a.only:
            pairs = [p for p in pairs if a.only in p[0]]
        for label, s0, s1, extra, *base_extra in pairs:
            for method in a.methods.split(","):
                if "--delta-paths" in extra and method == "pt":
                    continue
                t0 = t1 = float("inf")
                for _ in range(a.repeats):
                    t0 = min(t0, timed(s0, method, a, tmp, *base_extra)[0])
                    t, st = timed(s1, method, a, tmp, extra)
                    t1 = min(t1, t)
                on = [p["stage"] for p in st.get("plan", []) if p.get("on")]
                print("| %s | %s | %.3f | %.3f | %+.1f%% | %s |" % (label, method, t0, t1, 100 * (t1 / t0 - 1),
                                                                    ", ".join(on)), flush=True)
        if a.only:
            return 0
        t0 = t1 = float("inf")
        for _ in range(a.repeats):
            t0 = min(t0, timed("builtin:cornell_box", "vpl-cuts", a, tmp)[0])
            t1 = min(t1, timed("builtin:cornell_box", "vsl-cuts", a, tmp)[0])
        print("| diffuse Cornell box: vpl-cuts -> vsl-cuts | both | %.3f | %.3f | %+.1f%% | |" % (t0, t1,
                                                                                             100 * (t1 / t0 - 1)))
        if a.plain_cli:
            for method in a.methods.split(","):
                t0 = t1 = float("inf")
                w0, w1 = [], []
                for _ in range(a.repeats):
                    t0 = min(t0, timed(base, method, a, tmp, cli=a.plain_cli, wall=w0)[0])
                    t1 = min(t1, timed(base, method, a, tmp, wall=w1)[0])
                print("| without MPI -> built with MPI, run alone | %s | %.3f | %.3f | %+.1f%% | wall %.3f -> %.3f s, "
                      "%+.1f%% |" % (method, t0, t1, 100 * (t1 / t0 - 1), min(w0), min(w1), 100 * (min(w1) / min(w0) - 1)),
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
