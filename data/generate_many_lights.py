#!/usr/bin/env python3
"""Generate the many-light scenes (real emitters by the ten thousand) for vslcuts.

Pure Python 3 standard library. Unlike generate_scenes.py these are not
built-in scenes: they are large, so they are written on demand (by the bench
and by you) with an external .bin buffer beside the .gltf:

    python3 data/generate_many_lights.py hall --count 100000 --out build/scenes
    python3 data/generate_many_lights.py street --count 10000 --out build/scenes

hall    A 60 x 60 x 6 m hall with 25 pillars, lit only by COUNT small emissive
        quads under the ceiling (jittered grid, random size, 4 colours x 4
        radiance levels spanning 8x): power varies ~30x between quads.
        With --equal-power, a quad's level is drawn with odds inverse to its
        radiance, so that the four levels carry equal power (the case where
        power sampling is nearly as good as the tree, and cheaper).
chandelier
        A 16 x 16 x 8 m room lit only by a chandelier: COUNT small emissive
        cubes within 0.6 m of a point 2 m under the ceiling, their four
        radiance levels carrying equal power. Every lit point is far from the
        cluster against its size, so a light tree's choice is power sampling's
        and costs its traversal: the case where power sampling wins.
street  A 1 x 1 km grid of streets between box buildings of random height,
        lit only by COUNT spot lights on 6 m poles along the streets (random
        intensity and colour), camera at street level. Night: no environment.

The output is deterministic for a given scene and count (seeded RNG).
Conventions as in data/README.md (metres, +Y up, camera looks down -Z).
"""

import argparse
import json
import math
import os
import random
import sys
from array import array

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import generate_scenes as gs  # noqa: E402  (material helpers and conventions)

FLOAT, UNSIGNED_INT, TRIANGLES = 5126, 5125, 4


class Writer:
    """glTF with one external buffer; each mesh is (positions, indices, material)."""

    def __init__(self, name):
        self.name = name
        self.buf = bytearray()
        self.views, self.accessors, self.meshes, self.nodes = [], [], [], []
        self.materials, self.lights = [], []

    def _view(self, arr):
        while len(self.buf) % 4:
            self.buf.append(0)
        off = len(self.buf)
        if sys.byteorder != "little":
            arr = array(arr.typecode, arr)
            arr.byteswap()
        data = arr.tobytes()
        self.buf.extend(data)
        self.views.append({"buffer": 0, "byteOffset": off, "byteLength": len(data)})
        return len(self.views) - 1

    def mesh(self, name, positions, indices, material):
        n = len(positions) // 3
        lo = [min(positions[i::3]) for i in range(3)]
        hi = [max(positions[i::3]) for i in range(3)]
        pa = len(self.accessors)
        self.accessors.append({"bufferView": self._view(positions), "componentType": FLOAT,
                               "count": n, "type": "VEC3", "min": lo, "max": hi})
        self.accessors.append({"bufferView": self._view(indices), "componentType": UNSIGNED_INT,
                               "count": len(indices), "type": "SCALAR"})
        self.meshes.append({"name": name, "primitives": [
            {"attributes": {"POSITION": pa}, "indices": pa + 1, "material": material,
             "mode": TRIANGLES}]})
        self.nodes.append({"name": name, "mesh": len(self.meshes) - 1})

    def material(self, m):
        self.materials.append(m)
        return len(self.materials) - 1

    def camera(self, position, rotation, yfov_deg, zfar):
        self.nodes.append({"name": "camera", "camera": 0, "translation": list(position),
                           "rotation": list(rotation)})
        self.cam = {"type": "perspective", "perspective": {
            "aspectRatio": 1.0, "yfov": math.radians(yfov_deg), "znear": 0.05, "zfar": zfar}}

    def write(self, out_dir, stem):
        os.makedirs(out_dir, exist_ok=True)
        used = set()
        for m in self.materials:
            used.update(m.get("extensions", {}).keys())
        if self.lights:
            used.add(gs.EXT_LIGHTS)
        doc = {"asset": {"version": "2.0", "generator": "vslcuts data/generate_many_lights.py"},
               "scene": 0, "scenes": [{"name": self.name, "nodes": list(range(len(self.nodes)))}],
               "nodes": self.nodes, "meshes": self.meshes, "materials": self.materials,
               "cameras": [self.cam], "accessors": self.accessors, "bufferViews": self.views,
               "buffers": [{"byteLength": len(self.buf), "uri": stem + ".bin"}]}
        if used:
            doc["extensionsUsed"] = sorted(used)
        if self.lights:
            doc["extensions"] = {gs.EXT_LIGHTS: {"lights": self.lights}}
        with open(os.path.join(out_dir, stem + ".bin"), "wb") as f:
            f.write(self.buf)
        path = os.path.join(out_dir, stem + ".gltf")
        with open(path, "w") as f:
            json.dump(doc, f)
            f.write("\n")
        return path


class Soup:
    """Positions and indices of axis-aligned quads and boxes."""

    def __init__(self):
        self.p = array("f")
        self.i = array("I")

    def quad(self, a, b, c, d):
        """Counter-clockwise seen from the side it faces."""
        base = len(self.p) // 3
        for v in (a, b, c, d):
            self.p.extend(v)
        self.i.extend((base, base + 1, base + 2, base, base + 2, base + 3))

    def box_out(self, lo, hi, skip_bottom=True, skip_top=False):
        x0, y0, z0 = lo
        x1, y1, z1 = hi
        self.quad((x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1))  # +z
        self.quad((x1, y0, z0), (x0, y0, z0), (x0, y1, z0), (x1, y1, z0))  # -z
        self.quad((x1, y0, z1), (x1, y0, z0), (x1, y1, z0), (x1, y1, z1))  # +x
        self.quad((x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0))  # -x
        if not skip_top:
            self.quad((x0, y1, z1), (x1, y1, z1), (x1, y1, z0), (x0, y1, z0))  # +y
        if not skip_bottom:
            self.quad((x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1))  # -y

    def box_in(self, lo, hi):
        """A closed room: faces point inwards."""
        x0, y0, z0 = lo
        x1, y1, z1 = hi
        self.quad((x0, y0, z0), (x0, y0, z1), (x1, y0, z1), (x1, y0, z0))  # floor, +y
        self.quad((x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1))  # ceiling, -y
        self.quad((x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0))  # back wall, +z
        self.quad((x1, y0, z1), (x0, y0, z1), (x0, y1, z1), (x1, y1, z1))  # front wall, -z
        self.quad((x0, y0, z1), (x0, y0, z0), (x0, y1, z0), (x0, y1, z1))  # left wall, +x
        self.quad((x1, y0, z0), (x1, y0, z1), (x1, y1, z1), (x1, y1, z0))  # right wall, -x


HALL_HALF, HALL_HEIGHT = 30.0, 6.0
PILLARS = [-20.0, -10.0, 0.0, 10.0, 20.0]
PILLAR_HALF = 0.5
LAMP_COLOURS = [(1.0, 0.85, 0.65), (1.0, 0.95, 0.9), (0.8, 0.9, 1.0), (1.0, 0.7, 0.5)]
LAMP_LEVELS = [0.75, 1.5, 3.0, 6.0]


def build_hall(count, seed=1, equal_power=False):
    rng = random.Random(seed)
    w = Writer("hall_%d" % count)
    # Odds of each radiance level: uniform, or inverse to the radiance (equal power per level).
    odds = [1.0 / level if equal_power else 1.0 for level in LAMP_LEVELS]
    room = Soup()
    room.box_in((-HALL_HALF, 0, -HALL_HALF), (HALL_HALF, HALL_HEIGHT, HALL_HALF))
    w.mesh("room", room.p, room.i, w.material(gs.lambert("walls", (0.6, 0.6, 0.6))))
    pil = Soup()
    for x in PILLARS:
        for z in PILLARS:
            pil.box_out((x - PILLAR_HALF, 0, z - PILLAR_HALF), (x + PILLAR_HALF, HALL_HEIGHT, z + PILLAR_HALF),
                        skip_top=True)
    w.mesh("pillars", pil.p, pil.i, w.material(gs.lambert("pillars", (0.5, 0.45, 0.4))))
    # COUNT quads on a jittered grid just under the ceiling, facing down; none inside a pillar.
    side = 2 * HALL_HALF - 1.0
    n = int(math.ceil(math.sqrt(count)))
    pitch = side / n
    y = HALL_HEIGHT - 0.05
    soups = [[Soup() for _ in LAMP_LEVELS] for _ in LAMP_COLOURS]
    placed = 0
    k = 0
    while placed < count:
        gi, gj = k % n, (k // n) % n
        k += 1
        x = -side / 2 + (gi + rng.uniform(0.25, 0.75)) * pitch
        z = -side / 2 + (gj + rng.uniform(0.25, 0.75)) * pitch
        h = 0.5 * pitch * rng.uniform(0.15, 0.45)
        if any(abs(x - px) < PILLAR_HALF + h and abs(z - pz) < PILLAR_HALF + h for px in PILLARS for pz in PILLARS):
            continue
        ci = rng.randrange(len(LAMP_COLOURS))
        li = rng.choices(range(len(LAMP_LEVELS)), odds)[0] if equal_power else rng.randrange(len(LAMP_LEVELS))
        s = soups[ci][li]
        s.quad((x - h, y, z - h), (x + h, y, z - h), (x + h, y, z + h), (x - h, y, z + h))  # faces -y
        placed += 1
    for ci, c in enumerate(LAMP_COLOURS):
        for li, level in enumerate(LAMP_LEVELS):
            s = soups[ci][li]
            if len(s.i):
                m = w.material(gs.emitter("lamp_%d_%d" % (ci, li), [level * v for v in c]))
                w.mesh("lamps_%d_%d" % (ci, li), s.p, s.i, m)
    # Looking down the hall: floor, pillars and walls; the lamps stay above the frame, so the
    # image measures the light they bring, not how well pixels resolve them.
    w.camera((0.0, 2.5, HALL_HALF - 2.0), gs.look_rotation(0.0, -25.0), 55.0, 200.0)
    return w


def build_chandelier(count, seed=3):
    rng = random.Random(seed)
    w = Writer("chandelier_%d" % count)
    room = Soup()
    room.box_in((-8.0, 0.0, -8.0), (8.0, 8.0, 8.0))
    w.mesh("room", room.p, room.i, w.material(gs.lambert("walls", (0.6, 0.6, 0.6))))
    soups = [Soup() for _ in LAMP_LEVELS]
    odds = [1.0 / level for level in LAMP_LEVELS]
    for _ in range(count):
        while True:  # a point in the ball of radius 0.6 m
            c = [rng.uniform(-0.6, 0.6) for _ in range(3)]
            if sum(v * v for v in c) <= 0.36:
                break
        h = rng.uniform(0.01, 0.03)
        x, y, z = c[0], 6.0 + c[1], c[2]
        s = soups[rng.choices(range(len(LAMP_LEVELS)), odds)[0]]
        s.box_out((x - h, y - h, z - h), (x + h, y + h, z + h), skip_bottom=False)
    for li, level in enumerate(LAMP_LEVELS):
        if len(soups[li].i):
            m = w.material(gs.emitter("lamp_%d" % li, [4 * level] * 3))
            w.mesh("lamps_%d" % li, soups[li].p, soups[li].i, m)
    w.camera((0.0, 2.0, 7.5), gs.look_rotation(0.0, 10.0), 60.0, 100.0)
    return w


CITY_HALF, BLOCK, STREET = 500.0, 50.0, 10.0


def build_street(count, seed=2):
    rng = random.Random(seed)
    w = Writer("street_%d" % count)
    ground = Soup()
    g = CITY_HALF + 50
    ground.quad((-g, 0, g), (g, 0, g), (g, 0, -g), (-g, 0, -g))
    w.mesh("ground", ground.p, ground.i, w.material(gs.lambert("asphalt", (0.25, 0.25, 0.25))))
    bld = Soup()
    nb = int(2 * CITY_HALF / BLOCK)
    for i in range(nb):
        for j in range(nb):
            x0 = -CITY_HALF + i * BLOCK + STREET / 2
            z0 = -CITY_HALF + j * BLOCK + STREET / 2
            hgt = rng.uniform(8.0, 40.0)
            bld.box_out((x0, 0, z0), (x0 + BLOCK - STREET, hgt, z0 + BLOCK - STREET))
    w.mesh("buildings", bld.p, bld.i, w.material(gs.lambert("facades", (0.5, 0.48, 0.45))))
    # Spot light definitions (colour x intensity); each lamp node uses one, pointing down.
    kinds = []
    for c in LAMP_COLOURS:
        for level in (150.0, 300.0, 600.0):
            w.lights.append({"type": "spot", "color": list(c), "intensity": level,
                             "spot": {"innerConeAngle": math.radians(35), "outerConeAngle": math.radians(55)}})
            kinds.append(len(w.lights) - 1)
    down = [round(v, 9) for v in gs.quat_axis_angle((1, 0, 0), -math.pi / 2)]
    for k in range(count):
        # A point on a street strip (half along x, half along z), 1.5 m from its kerb.
        line = -CITY_HALF + BLOCK * rng.randrange(nb + 1)
        along = rng.uniform(-CITY_HALF, CITY_HALF)
        off = (STREET / 2 - 1.5) * rng.choice((-1, 1))
        if k % 2:
            pos = (line + off, 6.0, along)
        else:
            pos = (along, 6.0, line + off)
        w.nodes.append({"name": "lamp%d" % k, "translation": [round(v, 4) for v in pos], "rotation": down,
                        "extensions": {gs.EXT_LIGHTS: {"light": kinds[rng.randrange(len(kinds))]}}})
    w.camera((0.0, 1.7, CITY_HALF - 20.0), gs.look_rotation(0.0, 4.0), 50.0, 3000.0)
    return w


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene", choices=["hall", "chandelier", "street"])
    ap.add_argument("--count", type=int, default=None, help="emitters (hall: 100000, chandelier: 500, street: 10000)")
    ap.add_argument("--equal-power", action="store_true", help="hall: the four radiance levels carry equal power")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build", "scenes"))
    a = ap.parse_args()
    count = a.count if a.count is not None else {"hall": 100000, "chandelier": 500, "street": 10000}[a.scene]
    if count < 1:
        ap.error("--count must be positive")
    if a.equal_power and a.scene != "hall":
        ap.error("--equal-power is a hall option")
    builders = {"hall": lambda: build_hall(count, equal_power=a.equal_power),
                "chandelier": lambda: build_chandelier(count), "street": lambda: build_street(count)}
    w = builders[a.scene]()
    print(w.write(a.out, "%s%s_%d" % (a.scene, "_equal" if a.equal_power else "", count)))


if __name__ == "__main__":
    main()
