#!/usr/bin/env python3
"""Writes the spot-lit rooms of the progressive benchmark into data/ (see data/README.md).

Two versions of one room that the project was not tuned on (not the glossy_room kitchen): a
6 x 3 x 5 m living room with a glossy floor, a brushed-metal sideboard, a Ward lacquer panel, a
matte sofa and a glossy low table. All light comes from one spot lamp standing in a corner and
aimed at the ceiling, so everything the camera sees is lit indirectly:

    spot_room_patch  a narrow spot (outer cone 7 deg) lights a small ceiling patch (about 0.35 m
                     across): the case virtual lights exist for, hard for a path tracer
    spot_room_wide   a wide spot (outer cone 45 deg) lights most of the ceiling: the case a path
                     tracer does well

Both spots carry the same power (the intensity scales with 1 / the cone's solid angle), so the
two rooms have about the same exposure. Pure Python 3 standard library; deterministic.

    python3 data/generate_spot_rooms.py
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import generate_scenes as gs  # noqa: E402

# The lamp's radiant power (W, per channel before the colour): a spot of outer half-angle t
# and inner 0.8 t emits about I * 2 pi (1 - cos t) (the falloff band counted as half).
SPOT_POWER = 150.0
LAMP = (1.9, 0.45, -1.5)  # by the back wall, on a low stand


def spot_intensity(outer_deg):
    t = math.radians(outer_deg)
    inner = 0.8 * t
    solid = 2 * math.pi * (1 - math.cos(inner)) + math.pi * (math.cos(inner) - math.cos(t))
    return SPOT_POWER / solid


def build(name, outer_deg):
    b = gs.GltfBuilder(name)
    X0, X1, Y0, Y1, Z0, Z1 = -3.0, 3.0, 0.0, 3.0, -2.5, 2.5
    mats = {
        "floor": b.material(gs.dielectric("floor_oak_lacquer", (0.42, 0.30, 0.20), 0.22)),
        "wall": b.material(gs.lambert("wall_grey", (0.62, 0.63, 0.64))),
        "ceiling": b.material(gs.lambert("ceiling_white", (0.80, 0.80, 0.78))),
    }
    gs.room_shell(b, mats, (X0, Y0, Z0), (X1, Y1, Z1), cell=0.3)

    # A brushed-metal sideboard along the back wall (anisotropic GGX, tangent along x).
    steel = b.material(gs.metal("sideboard_steel", [0.7, 0.72, 0.75], 0.3, anisotropy=0.6))
    md = gs.MeshData(with_tangents=True)
    gs.box(md, (-2.2, 0.0, Z0), (0.6, 0.75, Z0 + 0.45), skip=("-z", "-y"),
           tangent=(1.0, 0.0, 0.0), fallback=(0.0, 1.0, 0.0))
    b.add_mesh_node("sideboard", [(md, steel)])
    # A Ward lacquer panel on the left wall.
    lacquer = b.material(gs.ward("panel_ward", [0.08, 0.10, 0.14], [0.45, 0.45, 0.45], 0.06, 0.18))
    md = gs.MeshData(with_tangents=True)
    xs = X0 + 0.003
    gs.quad(md, [(xs, 0.6, -1.6), (xs, 0.6, 1.2), (xs, 2.1, 1.2), (xs, 2.1, -1.6)],
            (1.0, 0.0, 0.0), tangent=(0.0, 0.0, 1.0))
    b.add_mesh_node("panel", [(md, lacquer)])
    # A matte sofa (seat, back, arms) by the right wall and a glossy low table.
    fabric = b.material(gs.lambert("sofa_fabric", (0.30, 0.36, 0.45)))
    md = gs.MeshData()
    gs.box(md, (1.8, 0.0, -0.9), (2.7, 0.42, 1.3), skip=("-y",))       # seat
    gs.box(md, (2.7, 0.0, -0.9), (X1, 0.9, 1.3), skip=("-y", "+x"))   # back, against the wall
    gs.box(md, (1.8, 0.42, -0.9), (2.7, 0.62, -0.7))                   # arm
    gs.box(md, (1.8, 0.42, 1.1), (2.7, 0.62, 1.3))                     # arm
    b.add_mesh_node("sofa", [(md, fabric)])
    table = b.material(gs.dielectric("table_glossy_black", (0.03, 0.03, 0.03), 0.12))
    md = gs.MeshData()
    gs.box(md, (-0.2, 0.0, -0.4), (1.2, 0.38, 0.5), skip=("-y",))
    b.add_mesh_node("low_table", [(md, table)])
    # The lamp's stand: a thin matte column under the spot.
    stand = b.material(gs.lambert("stand_dark", (0.06, 0.06, 0.06)))
    md = gs.MeshData()
    lx, ly, lz = LAMP
    gs.box(md, (lx - 0.04, 0.0, lz - 0.04), (lx + 0.04, ly - 0.03, lz + 0.04), skip=("-y",))
    b.add_mesh_node("lamp_stand", [(md, stand)])

    # The spot points straight up (its local -Z turned to +Y: 90 degrees about +X).
    inten = spot_intensity(outer_deg)
    b.lights.append({"name": "spot", "type": "spot", "color": [1.0, 0.9, 0.75], "intensity": gs._r(inten, 4),
                     "spot": {"innerConeAngle": gs._r(math.radians(0.8 * outer_deg), 6),
                              "outerConeAngle": gs._r(math.radians(outer_deg), 6)}})
    q = gs.quat_axis_angle((1, 0, 0), math.radians(90.0))
    b.nodes.append({"name": "spot", "translation": [float(c) for c in LAMP],
                    "rotation": [gs._r(c, 9) for c in q],
                    "extensions": {gs.EXT_LIGHTS: {"light": len(b.lights) - 1}}})

    # Camera by the front wall, looking at the back-left of the room (the lamp's corner out of view).
    b.add_camera("camera", (0.9, 1.5, 2.3), gs.look_rotation(20.0, -15.0), math.radians(60.0))
    return b


def main():
    out = []
    for name, deg in (("spot_room_patch", 7.0), ("spot_room_wide", 45.0)):
        path = build(name, deg).write(os.path.join(gs.DATA_DIR, name + ".gltf"))
        doc, tris = gs.validate(path)
        gs.visibility_test(name, doc, tris, closed=True, allow_emitter=False)
        print("%s: OK, %d triangles, spot outer %.0f deg, intensity %.1f W/sr" % (
            os.path.relpath(path), len(tris), deg, spot_intensity(deg)))
        out.append(path)
    return out


if __name__ == "__main__":
    main()
