#!/usr/bin/env python3
"""Writes the cross-check scenes into data/ (see data/README.md): one scene for each kind of
public model on which the many-light methods once disagreed with the path tracer (issue #28),
built from scratch (no public file is copied):

    lamp_shade      a table lamp: a point light (most of the power) in a bulb of 544 dim emissive
                    triangles, inside a rough transmitting shade, two weak point lights in the
                    room (the Khronos LightsPunctualLamp kind: punctual and emissive together)
    panel_box       a closed box lit by a 12 x 12 grid of emissive triangles in the ceiling, with
                    a rough and a smooth metal box and a mirror sphere (the nvpro Cornell box kind)
    emissive_orb    close up: a smooth metal sphere lit only by the emissive patches of its own
                    texture, a smaller smooth metal sphere beside it, a matte floor and wall (the
                    DamagedHelmet kind: an emissive texture on curved smooth metal)

The small bright spheres over glossy plates are data/veach_mis.gltf. Pure Python 3 standard
library; deterministic.

    python3 data/generate_cross_check.py
"""
import math
import os
import struct
import sys
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import generate_scenes as gs  # noqa: E402

EXT_TRANSMISSION = "KHR_materials_transmission"


def png_rgb(width, height, pixel):
    """An 8-bit RGB PNG of pixel(x, y) -> (r, g, b) in 0..255 (zlib and crc32 of the stdlib)."""
    rows = b"".join(b"\x00" + bytes(c for x in range(width) for c in pixel(x, y)) for y in range(height))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xffffffff)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b""))


def room(b, lo, hi, wall_rgb=(0.6, 0.6, 0.6)):
    mats = {"floor": b.material(gs.lambert("floor_" + b.scene_name, (0.45, 0.42, 0.38))),
            "wall": b.material(gs.lambert("wall_" + b.scene_name, wall_rgb)),
            "ceiling": b.material(gs.lambert("ceiling_" + b.scene_name, (0.75, 0.75, 0.75)))}
    gs.room_shell(b, mats, lo, hi, cell=0.4)


def build_lamp_shade():
    b = gs.GltfBuilder("lamp_shade")
    room(b, (-2.0, 0.0, -2.0), (2.0, 2.6, 2.0))
    table = b.material(gs.dielectric("table_varnish", (0.35, 0.22, 0.12), 0.25))
    md = gs.MeshData()
    gs.box(md, (-0.6, 0.0, -0.5), (0.6, 0.7, 0.5), skip=("-y",))
    b.add_mesh_node("table", [(md, table)])
    # The shade: an open frustum (no top or bottom) of a rough, mostly transmitting dielectric.
    shade = {"name": "shade_rough_transmitting",
             "pbrMetallicRoughness": {"baseColorFactor": [0.95, 0.9, 0.8, 1.0], "metallicFactor": 0.0,
                                      "roughnessFactor": 0.6},
             "doubleSided": True, "extensions": {EXT_TRANSMISSION: {"transmissionFactor": 0.85}}}
    sm = b.material(shade)
    md = gs.MeshData()
    cx, cz, y0, y1, r0, r1, n = 0.0, 0.0, 0.95, 1.25, 0.22, 0.14, 24
    for i in range(n):
        a0, a1 = 2 * math.pi * i / n, 2 * math.pi * (i + 1) / n
        p = [(cx + r0 * math.cos(a0), y0, cz + r0 * math.sin(a0)), (cx + r0 * math.cos(a1), y0, cz + r0 * math.sin(a1)),
             (cx + r1 * math.cos(a1), y1, cz + r1 * math.sin(a1)), (cx + r1 * math.cos(a0), y1, cz + r1 * math.sin(a0))]
        mid = gs.mul(gs.add(p[0], p[2]), 0.5)
        gs.quad(md, p, gs.sub(mid, (cx, mid[1], cz)))  # facing out; the thin wall is two-sided
    b.add_mesh_node("shade", [(md, sm)])
    # The stem, and the bulb: 544 emissive triangles carrying 2 W in all.
    stem = b.material(gs.metal("stem_brass", [0.9, 0.7, 0.4], 0.3))
    md = gs.MeshData()
    gs.box(md, (-0.015, 0.7, -0.015), (0.015, 0.98, 0.015), skip=("-y",))
    b.add_mesh_node("stem", [(md, stem)])
    bulb_r = 0.04
    radiance = 2.0 / (math.pi * 4 * math.pi * bulb_r * bulb_r)
    bm = b.material(gs.emitter("bulb_glow", (radiance, 0.85 * radiance, 0.6 * radiance), base_rgb=(0.8, 0.8, 0.8)))
    md = gs.MeshData()
    gs.uv_sphere(md, (0.0, 1.03, 0.0), bulb_r, nu=24, nv=12)
    b.add_mesh_node("bulb", [(md, bm)])
    # A point light just above the bulb (most of the light), two weak ones by the walls.
    b.add_point_light("filament", (0.0, 1.12, 0.0), (1.0, 0.85, 0.65), 6.0)
    b.add_point_light("accent_left", (-1.7, 2.2, -1.7), (0.7, 0.8, 1.0), 0.6)
    b.add_point_light("accent_right", (1.7, 2.2, -1.7), (1.0, 0.8, 0.7), 0.6)
    b.add_camera("camera", (0.0, 1.4, 1.9), gs.look_rotation(0.0, -15.0), math.radians(55.0))
    return b


def build_panel_box():
    b = gs.GltfBuilder("panel_box")
    X, Y, Z = 1.0, 2.0, 1.0
    walls = b.material(gs.lambert("box_white", (0.7, 0.7, 0.7)))
    red = b.material(gs.lambert("box_red", (0.6, 0.1, 0.08)))
    green = b.material(gs.lambert("box_green", (0.12, 0.5, 0.1)))
    md_w, md_r, md_g = gs.MeshData(), gs.MeshData(), gs.MeshData()
    gs.grid(md_w, (-X, 0.0, -Z), (2 * X, 0, 0), (0, 0, 2 * Z), 4, 4, (0.0, 1.0, 0.0))      # floor
    gs.grid(md_w, (-X, Y, -Z), (2 * X, 0, 0), (0, 0, 2 * Z), 4, 4, (0.0, -1.0, 0.0))       # ceiling
    gs.grid(md_w, (-X, 0.0, -Z), (2 * X, 0, 0), (0, Y, 0), 4, 4, (0.0, 0.0, 1.0))          # back
    gs.grid(md_w, (-X, 0.0, Z), (2 * X, 0, 0), (0, Y, 0), 4, 4, (0.0, 0.0, -1.0))          # front
    gs.grid(md_r, (-X, 0.0, -Z), (0, Y, 0), (0, 0, 2 * Z), 4, 4, (1.0, 0.0, 0.0))          # left
    gs.grid(md_g, (X, 0.0, -Z), (0, Y, 0), (0, 0, 2 * Z), 4, 4, (-1.0, 0.0, 0.0))          # right
    b.add_mesh_node("walls", [(md_w, walls), (md_r, red), (md_g, green)])
    # The panel: 12 x 12 cells (288 triangles) just below the ceiling, 30 W in all.
    half = 0.3
    radiance = 30.0 / (math.pi * (2 * half) ** 2)
    pm = b.material(gs.emitter("panel_glow", (radiance, radiance, 0.9 * radiance)))
    md = gs.MeshData()
    gs.grid(md, (-half, Y - 0.002, -half), (2 * half, 0, 0), (0, 0, 2 * half), 12, 12, (0.0, -1.0, 0.0))
    b.add_mesh_node("panel", [(md, pm)])
    rough = b.material(gs.metal("box_metal_rough", [0.9, 0.9, 0.92], 0.35))
    smooth = b.material(gs.metal("box_metal_smooth", [0.95, 0.8, 0.6], 0.08))
    md1, md2 = gs.MeshData(), gs.MeshData()
    gs.box(md1, (-0.7, 0.0, -0.6), (-0.15, 1.1, -0.05), skip=("-y",))
    gs.box(md2, (0.2, 0.0, -0.1), (0.65, 0.45, 0.35), skip=("-y",))
    b.add_mesh_node("boxes", [(md1, rough), (md2, smooth)])
    mirror = b.material(gs.metal("sphere_mirror", [0.95, 0.95, 0.95], 0.0))
    md = gs.MeshData()
    gs.uv_sphere(md, (0.45, 0.7, 0.15), 0.22, nu=32, nv=16)
    b.add_mesh_node("mirror_sphere", [(md, mirror)])
    b.add_camera("camera", (0.0, 1.0, 0.98), gs.look_rotation(0.0, 0.0), math.radians(70.0))
    return b


def build_emissive_orb():
    b = gs.GltfBuilder("emissive_orb")
    grey = b.material(gs.lambert("backdrop_matte", (0.5, 0.5, 0.5)))
    md = gs.MeshData()
    gs.quad(md, [(-3.0, 0.0, -2.0), (3.0, 0.0, -2.0), (3.0, 0.0, 3.0), (-3.0, 0.0, 3.0)], (0.0, 1.0, 0.0))
    gs.quad(md, [(-3.0, 0.0, -2.0), (3.0, 0.0, -2.0), (3.0, 3.0, -2.0), (-3.0, 3.0, -2.0)], (0.0, 0.0, 1.0))
    b.add_mesh_node("backdrop", [(md, grey)])
    # The orb: smooth metal (roughness 0.15) whose texture glows in bands and spots; the image
    # is 64 x 32, texture 0, emissive strength 20.
    b.materials.append({"name": "orb_metal_glow",
                        "pbrMetallicRoughness": {"baseColorFactor": [0.85, 0.85, 0.88, 1.0], "metallicFactor": 1.0,
                                                 "roughnessFactor": 0.15},
                        "emissiveFactor": [1.0, 0.8, 0.5], "emissiveTexture": {"index": 0},
                        "extensions": {gs.EXT_EMISSIVE_STRENGTH: {"emissiveStrength": 20.0}}})
    orb = len(b.materials) - 1
    b.material_by_name["orb_metal_glow"] = orb
    md, uvs = gs.MeshData(), []
    gs.uv_sphere(md, (0.0, 0.75, 0.0), 0.6, nu=48, nv=24, uvs=uvs)
    node = b.add_mesh_node("orb", [(md, orb)])
    prim = b.meshes[b.nodes[node]["mesh"]]["primitives"][0]
    prim["attributes"]["TEXCOORD_0"] = b._vec_accessor(uvs, 2, False)
    small = b.material(gs.metal("orb_small_chrome", [0.95, 0.95, 0.95], 0.05))
    md = gs.MeshData()
    gs.uv_sphere(md, (0.95, 0.3, 0.45), 0.3, nu=32, nv=16)
    b.add_mesh_node("small_orb", [(md, small)])

    def glow(x, y):
        band = 13 <= y <= 15 and x % 8 < 5          # a broken band around the equator
        spot = (x - 40) ** 2 + (y - 8) ** 2 <= 9    # a spot in the upper half
        v = 255 if band or spot else 0
        return (v, v, v)
    png = png_rgb(64, 32, glow)
    b.add_camera("camera", (0.2, 1.0, 1.9), gs.look_rotation(5.0, -10.0), math.radians(45.0))
    return b, png


def write_with_texture(b, png, path):
    doc = b.to_dict()
    # The image as a data URI of its own (a second buffer would need a view; a URI is simpler).
    import base64
    doc["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(png).decode("ascii")}]
    doc["samplers"] = [{"magFilter": 9729, "minFilter": 9729, "wrapS": 10497, "wrapT": 33071}]
    doc["textures"] = [{"sampler": 0, "source": 0}]
    import json
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    return path


def main():
    out = []
    for name, build in (("lamp_shade", build_lamp_shade), ("panel_box", build_panel_box)):
        path = build().write(os.path.join(gs.DATA_DIR, name + ".gltf"))
        doc, tris = gs.validate(path)
        print("%s: OK, %d triangles" % (os.path.relpath(path), len(tris)))
        out.append(path)
    b, png = build_emissive_orb()
    path = write_with_texture(b, png, os.path.join(gs.DATA_DIR, "emissive_orb.gltf"))
    doc, tris = gs.validate(path)
    print("%s: OK, %d triangles" % (os.path.relpath(path), len(tris)))
    out.append(path)
    return out


if __name__ == "__main__":
    main()
