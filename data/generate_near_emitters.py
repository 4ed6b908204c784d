#!/usr/bin/env python3
"""Writes data/wall_washer.gltf (see data/README.md): a large emitter close to a wall, where
next-event estimation by area is at its worst (the density of a point on the emitter, seen
from the wall beside it, varies as 1/d^2 over the emitter):

    wall_washer     a 4 x 2.6 x 4 m room, a 1.6 x 0.5 m panel (two triangles) hanging 5 cm
                    under the ceiling with its long edge 2 cm from the back wall, facing down;
                    Lambert walls, a rough metal cabinet against the back wall, the camera
                    looking at the back wall and floor.

Pure Python 3 standard library; deterministic.

    python3 data/generate_near_emitters.py
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import generate_scenes as gs  # noqa: E402


def build_wall_washer():
    b = gs.GltfBuilder("wall_washer")
    lo, hi = (-2.0, 0.0, -2.0), (2.0, 2.6, 2.0)
    mats = {"floor": b.material(gs.lambert("floor_wall_washer", (0.45, 0.42, 0.38))),
            "wall": b.material(gs.lambert("wall_wall_washer", (0.7, 0.7, 0.68))),
            "ceiling": b.material(gs.lambert("ceiling_wall_washer", (0.75, 0.75, 0.75)))}
    gs.room_shell(b, mats, lo, hi, cell=0.4)
    # The panel: 40 W over 1.6 x 0.5 m, Lambertian, facing down.
    w, d, y = 1.6, 0.5, hi[1] - 0.05
    z0 = lo[2] + 0.02
    radiance = 40.0 / (math.pi * w * d)
    pm = b.material(gs.emitter("washer_glow", (radiance, 0.95 * radiance, 0.85 * radiance)))
    md = gs.MeshData()
    gs.quad(md, [(-w / 2, y, z0), (w / 2, y, z0), (w / 2, y, z0 + d), (-w / 2, y, z0 + d)], (0.0, -1.0, 0.0))
    b.add_mesh_node("panel", [(md, pm)])
    metal = b.material(gs.metal("cabinet_metal", [0.85, 0.85, 0.88], 0.3))
    cm = gs.MeshData()
    gs.box(cm, (0.6, 0.0, lo[2] + 0.01), (1.4, 0.9, lo[2] + 0.5), skip=("-y", "-z"))
    b.add_mesh_node("cabinet", [(cm, metal)])
    cam = (0.0, 1.3, 1.9)
    b.add_camera("camera", cam, gs.look_rotation(0.0, -8.0), math.radians(65.0))
    return b


def main():
    path = build_wall_washer().write(os.path.join(gs.DATA_DIR, "wall_washer.gltf"))
    doc, tris = gs.validate(path)
    print("%s: OK, %d triangles" % (os.path.relpath(path), len(tris)))
    return [path]


if __name__ == "__main__":
    main()
