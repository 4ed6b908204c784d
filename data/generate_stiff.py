#!/usr/bin/env python3
"""Writes the stiff scenes of the stability suite into data/stiff/ (see data/README.md).

Each scene isolates one case where a VSL estimator is numerically stiff (data/README.md lists
them); the radius extremes (tiny and huge spheres, shading points inside spheres) are method options applied to
these scenes by the suite. Uses the builder of generate_scenes.py (standard library only).
"""
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import generate_scenes as gs  # noqa: E402

OUT = os.path.join(gs.DATA_DIR, "stiff")


def closed_box(b, size, wall_mat, floor_mat=None, back_mat=None):
    """Room [0,size]^3 with inward normals."""
    s = size
    inside = (s / 2, s / 2, s / 2)
    faces = {"floor": [(0, 0, 0), (s, 0, 0), (s, 0, s), (0, 0, s)],
             "ceiling": [(0, s, 0), (s, s, 0), (s, s, s), (0, s, s)],
             "back": [(0, 0, 0), (s, 0, 0), (s, s, 0), (0, s, 0)],
             "front": [(0, 0, s), (s, 0, s), (s, s, s), (0, s, s)],
             "left": [(0, 0, 0), (0, 0, s), (0, s, s), (0, s, 0)],
             "right": [(s, 0, 0), (s, 0, s), (s, s, s), (s, s, 0)]}
    for name, pts in faces.items():
        mat = floor_mat if (name == "floor" and floor_mat is not None) else \
            back_mat if (name == "back" and back_mat is not None) else wall_mat
        tangents = b.materials[mat].get("extras") or b.materials[mat].get("extensions", {}).get(gs.EXT_ANISOTROPY)
        md = gs.MeshData(with_tangents=bool(tangents))
        gs.quad(md, pts, gs.sub(inside, gs.centroid(pts)), tangent=(1.0, 0.0, 0.0), fallback=(0.0, 0.0, 1.0))
        b.add_mesh_node(name, [(md, mat)])


def ceiling_light(b, size, frac, radiance, name="light"):
    s, h = size, size * 0.999
    lo, hi = s * (0.5 - frac / 2), s * (0.5 + frac / 2)
    md = gs.MeshData()
    gs.quad(md, [(lo, h, lo), (hi, h, lo), (hi, h, hi), (lo, h, hi)], (0.0, -1.0, 0.0))
    b.add_mesh_node(name, [(md, b.material(gs.emitter(name, radiance)))])


def camera_in_box(b, size):
    b.add_camera("camera", (size / 2, size / 2, size * 0.95), (0.0, 0.0, 0.0, 1.0), math.radians(70))


def sharp_lobes():
    b = gs.GltfBuilder("stiff_sharp_lobes")
    wall = b.material(gs.lambert("wall", (0.5, 0.5, 0.5)))
    floor = b.material(gs.metal("near_mirror_metal", [0.9, 0.9, 0.9], 0.03))  # GGX alpha ~ 1e-3
    back = b.material(gs.ward("near_mirror_ward", [0.02, 0.02, 0.02], [0.9, 0.9, 0.9], 1e-3, 1e-3))
    closed_box(b, 1.0, wall, floor, back)
    ceiling_light(b, 1.0, 0.2, (10.0, 10.0, 10.0))
    camera_in_box(b, 1.0)
    return b


def grazing():
    """A long low corridor lit from one end: floor and ceiling see the light at grazing angles."""
    b = gs.GltfBuilder("stiff_grazing")
    L, W, H = 10.0, 1.0, 0.2
    wall = b.material(gs.lambert("wall", (0.6, 0.6, 0.6)))
    glossy = b.material(gs.dielectric("glossy_floor", (0.4, 0.4, 0.4), 0.2))
    inside = (W / 2, H / 2, L / 2)
    faces = {"floor": ([(0, 0, 0), (W, 0, 0), (W, 0, L), (0, 0, L)], glossy),
             "ceiling": ([(0, H, 0), (W, H, 0), (W, H, L), (0, H, L)], wall),
             "left": ([(0, 0, 0), (0, 0, L), (0, H, L), (0, H, 0)], wall),
             "right": ([(W, 0, 0), (W, 0, L), (W, H, L), (W, H, 0)], wall),
             "far": ([(0, 0, 0), (W, 0, 0), (W, H, 0), (0, H, 0)], wall)}
    for name, (pts, mat) in faces.items():
        md = gs.MeshData()
        gs.quad(md, pts, gs.sub(inside, gs.centroid(pts)))
        b.add_mesh_node(name, [(md, mat)])
    md = gs.MeshData()  # emitting end wall, facing down the corridor
    gs.quad(md, [(0, 0, L), (W, 0, L), (W, H, L), (0, H, L)], (0.0, 0.0, -1.0))
    b.add_mesh_node("light", [(md, b.material(gs.emitter("light", (5.0, 5.0, 5.0))))])
    b.add_camera("camera", (W / 2, H / 2, L * 0.9), (0.0, 0.0, 0.0, 1.0), math.radians(40))
    return b


def flux_range():
    """Two emitters whose powers differ by 1e12: a 1 mm^2 one at 1e6 and a large one at 1e-6."""
    b = gs.GltfBuilder("stiff_flux_range")
    wall = b.material(gs.lambert("wall", (0.5, 0.5, 0.5)))
    closed_box(b, 1.0, wall)
    ceiling_light(b, 1.0, 0.001, (1e6, 1e6, 1e6), "tiny_bright")
    md = gs.MeshData()
    gs.quad(md, [(0.001, 0.1, 0.1), (0.001, 0.1, 0.9), (0.001, 0.9, 0.9), (0.001, 0.9, 0.1)], (1.0, 0.0, 0.0))
    b.add_mesh_node("large_dim", [(md, b.material(gs.emitter("large_dim", (1e-6, 1e-6, 1e-6))))])
    camera_in_box(b, 1.0)
    return b


def crevice():
    """A 3-degree wedge between two glossy plates lit from above: virtual lights crowd along the
    edge (near-coincident positions), shading points sit inside their spheres."""
    b = gs.GltfBuilder("stiff_crevice")
    wall = b.material(gs.lambert("wall", (0.5, 0.5, 0.5)))
    plate = b.material(gs.dielectric("plate", (0.6, 0.6, 0.6), 0.3))
    closed_box(b, 2.0, wall)
    a = math.radians(3.0)
    o = (0.5, 0.2, 0.5)
    L = 1.0
    md = gs.MeshData()
    p0 = [o, (o[0] + L, o[1], o[2]), (o[0] + L, o[1], o[2] + L), (o[0], o[1], o[2] + L)]
    gs.quad(md, p0, (0.0, 1.0, 0.0))
    dy = L * math.sin(a)
    p1 = [o, (o[0] + L * math.cos(a), o[1] + dy, o[2]), (o[0] + L * math.cos(a), o[1] + dy, o[2] + L),
          (o[0], o[1], o[2] + L)]
    gs.quad(md, p1, (math.sin(a), -math.cos(a), 0.0))
    b.add_mesh_node("wedge", [(md, plate)])
    ceiling_light(b, 2.0, 0.3, (8.0, 8.0, 8.0))
    b.add_camera("camera", (1.0, 1.0, 1.9), gs.look_rotation(0, -25), math.radians(60))
    return b


def cornell_scaled(cb, col, factor, name):
    saved = gs._mm
    gs._mm = lambda p: (p[0] * gs.MM * factor, p[1] * gs.MM * factor, p[2] * gs.MM * factor)
    try:
        b, _ = gs.build_cornell(cb, col, glossy=True)
    finally:
        gs._mm = saved
    b.scene_name = name
    return b


def main():
    with open(sys.argv[1] if len(sys.argv) > 1 else gs.DEFAULT_CORNELL_JSON) as f:
        cb = json.load(f)
    col = gs.cornell_colours(cb)
    scenes = [sharp_lobes(), grazing(), flux_range(), crevice(),
              cornell_scaled(cb, col, 1e-3, "stiff_scale_1e-3"), cornell_scaled(cb, col, 1e4, "stiff_scale_1e4")]
    for b in scenes:
        path = b.write(os.path.join(OUT, b.scene_name.replace("stiff_", "") + ".gltf"))
        print("wrote", os.path.relpath(path, gs.DATA_DIR))


if __name__ == "__main__":
    main()
