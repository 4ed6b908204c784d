#!/usr/bin/env python3
"""Generate the glTF 2.0 scenes used by vslcuts.

Pure Python 3 standard library. Writes self-contained .gltf files (binary
buffer embedded as a base64 data URI) into data/ and tests/data/, then
re-reads every file and validates it.

Usage:
    python3 data/generate_scenes.py [path/to/cornell_box_data.json]
                                    [--estimate-exposure]

Conventions (shared with the renderer): metres, +Y up, glTF cameras look
down -Z, triangles only, flat per-face normals that agree with the CCW
winding, walls of closed rooms face into the room. See data/README.md.
"""

import argparse
import base64
import json
import math
import os
import random
import struct
import sys
from array import array

SCRIPT_DIR = os.path.dirname(os.path.abspath(__file__))
DATA_DIR = SCRIPT_DIR
TEST_DATA_DIR = os.path.normpath(os.path.join(SCRIPT_DIR, "..", "tests", "data"))
DEFAULT_CORNELL_JSON = os.path.normpath(
    os.path.join(SCRIPT_DIR, "cornell_box_data.json"))
GENERATOR = "vslcuts data/generate_scenes.py"
DATA_URI_PREFIX = "data:application/octet-stream;base64,"

# glTF enums
FLOAT = 5126
UNSIGNED_INT = 5125
UNSIGNED_SHORT = 5123
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963
TRIANGLES = 4

EXT_IOR = "KHR_materials_ior"
EXT_EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"
EXT_ANISOTROPY = "KHR_materials_anisotropy"
EXT_LIGHTS = "KHR_lights_punctual"


# --------------------------------------------------------------------------
# Small vector helpers (tuples of 3 floats)
# --------------------------------------------------------------------------

def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0])


def length(a):
    return math.sqrt(dot(a, a))


def normalize(a):
    n = length(a)
    if n == 0.0:
        raise ValueError("cannot normalise a zero vector")
    return (a[0] / n, a[1] / n, a[2] / n)


def centroid(points):
    s = (0.0, 0.0, 0.0)
    for p in points:
        s = add(s, p)
    return mul(s, 1.0 / len(points))


def newell_normal(points):
    """Unnormalised polygon normal (Newell's method), follows the winding."""
    nx = ny = nz = 0.0
    for i, p in enumerate(points):
        q = points[(i + 1) % len(points)]
        nx += (p[1] - q[1]) * (p[2] + q[2])
        ny += (p[2] - q[2]) * (p[0] + q[0])
        nz += (p[0] - q[0]) * (p[1] + q[1])
    return (nx, ny, nz)


def quat_axis_angle(axis, angle_rad):
    """Unit quaternion (x, y, z, w) for a rotation about axis."""
    ax = normalize(axis)
    s = math.sin(0.5 * angle_rad)
    return (ax[0] * s, ax[1] * s, ax[2] * s, math.cos(0.5 * angle_rad))


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def quat_rotate(q, v):
    qv = (q[0], q[1], q[2])
    w = q[3]
    t = mul(cross(qv, v), 2.0)
    return add(add(v, mul(t, w)), cross(qv, t))


def to_f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


# --------------------------------------------------------------------------
# Spectral -> RGB (Cornell box)
# --------------------------------------------------------------------------

def _piecewise_gaussian(lam, mu, sigma_lo, sigma_hi):
    t = (lam - mu) / (sigma_lo if lam < mu else sigma_hi)
    return math.exp(-0.5 * t * t)


def cie1931_xyz_wyman(lam):
    """CIE 1931 2-degree CMFs, multi-lobe piecewise-Gaussian fit of
    Wyman, Sloan & Shirley 2013 (JCGT 2(2), eqs. 2-4). lam in nm."""
    g = _piecewise_gaussian
    x = (1.056 * g(lam, 599.8, 37.9, 31.0) + 0.362 * g(lam, 442.0, 16.0, 26.7)
         - 0.065 * g(lam, 501.1, 20.4, 26.2))
    y = 0.821 * g(lam, 568.8, 46.9, 40.5) + 0.286 * g(lam, 530.9, 16.3, 31.1)
    z = 1.217 * g(lam, 437.0, 11.8, 36.0) + 0.681 * g(lam, 459.0, 26.0, 13.8)
    return (x, y, z)


# XYZ -> linear sRGB (IEC 61966-2-1, D65 primaries), Lindbloom's precise values
XYZ_TO_SRGB = ((3.2404542, -1.5371385, -0.4985314),
               (-0.9692660, 1.8760108, 0.0415560),
               (0.0556434, -0.2040259, 1.0572252))


def mat3_apply(m, v):
    return tuple(m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2] for i in range(3))


def luminance_rec709(rgb):
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]


def interp_spectrum(samples, lam):
    """Piecewise-linear interpolation of [(nm, value), ...] (clamped ends)."""
    if lam <= samples[0][0]:
        return samples[0][1]
    if lam >= samples[-1][0]:
        return samples[-1][1]
    lo, hi = 0, len(samples) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if samples[mid][0] <= lam:
            lo = mid
        else:
            hi = mid
    (l0, v0), (l1, v1) = samples[lo], samples[hi]
    return v0 + (v1 - v0) * (lam - l0) / (l1 - l0)


class SpectralConverter:
    """Spectrum -> XYZ (equal-energy illuminant over [lam_min, lam_max])
    -> linear sRGB, white balanced so that a perfect reflector -> (1,1,1)."""

    def __init__(self, lam_min, lam_max, step=0.25):
        n = int(round((lam_max - lam_min) / step))
        self.lams = [lam_min + i * (lam_max - lam_min) / n for i in range(n + 1)]
        # trapezoidal weights
        h = (lam_max - lam_min) / n
        self.weights = [h] * (n + 1)
        self.weights[0] = self.weights[-1] = 0.5 * h
        self.cmf = [cie1931_xyz_wyman(l) for l in self.lams]
        y_int = sum(w * c[1] for w, c in zip(self.weights, self.cmf))
        self.k = 1.0 / y_int  # perfect reflector under E -> Y = 1
        self.white_xyz = self.xyz(lambda l: 1.0)
        self.white_rgb_raw = mat3_apply(XYZ_TO_SRGB, self.white_xyz)

    def xyz(self, spectrum_fn):
        X = Y = Z = 0.0
        for w, l, c in zip(self.weights, self.lams, self.cmf):
            s = spectrum_fn(l) * w
            X += s * c[0]
            Y += s * c[1]
            Z += s * c[2]
        return (self.k * X, self.k * Y, self.k * Z)

    def rgb(self, samples):
        """White-balanced linear sRGB of a piecewise-linear spectrum."""
        raw = mat3_apply(XYZ_TO_SRGB, self.xyz(lambda l: interp_spectrum(samples, l)))
        return tuple(raw[i] / self.white_rgb_raw[i] for i in range(3))


def cornell_colours(cb):
    """Return dict of material RGB values (and diagnostic info)."""
    refl = cb["reflectance"]
    lam_min = min(refl["white"][0][0], refl["red"][0][0], refl["green"][0][0])
    lam_max = max(refl["white"][-1][0], refl["red"][-1][0], refl["green"][-1][0])
    conv = SpectralConverter(lam_min, lam_max)
    out = {"white_xyz_E": conv.white_xyz, "white_rgb_raw": conv.white_rgb_raw,
           "range_nm": (lam_min, lam_max)}
    for name in ("white", "red", "green"):
        rgb = conv.rgb(refl[name])
        out[name + "_unclamped"] = rgb
        out[name] = tuple(min(max(c, 0.0), 0.99) for c in rgb)
    emission = [tuple(p) for p in cb["light_emission"]]
    light_rel = conv.rgb(emission)
    target_rgb = cb["common_rgb_approximations"]["tungsten_bitterli"]["light_radiance"]
    target_y = luminance_rec709(target_rgb)
    scale = target_y / luminance_rec709(light_rel)
    light = tuple(max(c * scale, 0.0) for c in light_rel)
    out["light_relative"] = light_rel
    out["light_scale"] = scale
    out["light"] = light
    out["light_target_rgb"] = tuple(target_rgb)
    out["light_target_Y"] = target_y
    return out


# --------------------------------------------------------------------------
# Mesh building
# --------------------------------------------------------------------------

class MeshData:
    """Triangle soup with per-vertex POSITION / NORMAL (/ TANGENT)."""

    def __init__(self, with_tangents=False):
        self.positions = []
        self.normals = []
        self.tangents = []
        self.indices = []
        self.with_tangents = with_tangents
        self.flipped = 0  # number of input polygons whose winding was reversed

    def add_vertex(self, p, n, t=None):
        self.positions.append(tuple(float(c) for c in p))
        self.normals.append(n)
        if self.with_tangents:
            if t is None:
                raise ValueError("mesh needs tangents")
            self.tangents.append((t[0], t[1], t[2], 1.0))
        return len(self.positions) - 1

    @property
    def triangle_count(self):
        return len(self.indices) // 3


def _tangent_for(n, tangent_dir, fallback_dir):
    """Unit tangent in the plane orthogonal to n, as close as possible to
    tangent_dir (or fallback_dir if tangent_dir is (nearly) parallel to n)."""
    for d in (tangent_dir, fallback_dir, (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)):
        if d is None:
            continue
        d = normalize(d)
        t = sub(d, mul(n, dot(n, d)))
        if length(t) > 0.1:
            return normalize(t)
    raise AssertionError("no tangent found")


def _oriented(points, facing):
    """Return points ordered so that their winding normal agrees with facing."""
    if dot(newell_normal(points), facing) < 0.0:
        return list(reversed(points)), True
    return list(points), False


def triangle(md, a, b, c, facing, tangent=None, fallback=None):
    """One flat-shaded triangle; winding fixed so its normal agrees with facing."""
    pts, flipped = _oriented([a, b, c], facing)
    n = normalize(cross(sub(pts[1], pts[0]), sub(pts[2], pts[0])))
    t = _tangent_for(n, tangent, fallback) if md.with_tangents else None
    base = [md.add_vertex(p, n, t) for p in pts]
    md.indices.extend(base)
    md.flipped += int(flipped)
    return flipped


def quad(md, corners, facing, tangent=None, fallback=None):
    """Quad (4 corners in cyclic order), split as (0,1,2),(0,2,3). If the quad
    is not planar the two triangles get their own vertices/normals."""
    pts, flipped = _oriented(list(corners), facing)
    n0 = normalize(cross(sub(pts[1], pts[0]), sub(pts[2], pts[0])))
    n1 = normalize(cross(sub(pts[2], pts[0]), sub(pts[3], pts[0])))
    if dot(n0, n1) > 1.0 - 1e-12:
        t = _tangent_for(n0, tangent, fallback) if md.with_tangents else None
        v = [md.add_vertex(p, n0, t) for p in pts]
        md.indices.extend([v[0], v[1], v[2], v[0], v[2], v[3]])
    else:
        for tri, n in (((pts[0], pts[1], pts[2]), n0), ((pts[0], pts[2], pts[3]), n1)):
            t = _tangent_for(n, tangent, fallback) if md.with_tangents else None
            md.indices.extend([md.add_vertex(p, n, t) for p in tri])
    md.flipped += int(flipped)
    return flipped


def grid(md, origin, u, v, nu, nv, facing, tangent=None, fallback=None):
    """Planar parallelogram origin + [0,1]u + [0,1]v subdivided into nu x nv
    cells (2 triangles each, shared vertices, one flat normal)."""
    if dot(cross(u, v), facing) < 0.0:
        u, v, nu, nv = v, u, nv, nu
    n = normalize(cross(u, v))
    t = _tangent_for(n, tangent, fallback) if md.with_tangents else None
    idx = {}
    for j in range(nv + 1):
        for i in range(nu + 1):
            p = add(origin, add(mul(u, i / nu), mul(v, j / nv)))
            idx[i, j] = md.add_vertex(p, n, t)
    for j in range(nv):
        for i in range(nu):
            a, b, c, d = idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]
            md.indices.extend([a, b, c, a, c, d])


def _box_face_corners(lo, hi, axis, sign):
    c = hi[axis] if sign > 0 else lo[axis]
    a1, a2 = (axis + 1) % 3, (axis + 2) % 3
    pts = []
    for s1, s2 in ((0, 0), (1, 0), (1, 1), (0, 1)):
        p = [0.0, 0.0, 0.0]
        p[axis] = c
        p[a1] = hi[a1] if s1 else lo[a1]
        p[a2] = hi[a2] if s2 else lo[a2]
        pts.append(tuple(p))
    return pts


def box(md, lo, hi, skip=(), tangent=None, fallback=None):
    """Axis-aligned box with outward normals. skip: faces to omit, from
    '+x','-x','+y','-y','+z','-z' (e.g. faces lying on the floor or a wall)."""
    for axis, name in enumerate("xyz"):
        for sign in (1, -1):
            key = ("+" if sign > 0 else "-") + name
            if key in skip:
                continue
            facing = [0.0, 0.0, 0.0]
            facing[axis] = float(sign)
            quad(md, _box_face_corners(lo, hi, axis, sign), tuple(facing), tangent, fallback)


def frustum(md, bottom, top, skip=(), tangent=None, fallback=None):
    """Convex solid between two 4-gons (bottom/top, same cyclic order).
    skip may contain 'bottom', 'top' or side indices 0..3 (side i joins
    corner i and i+1)."""
    c = centroid(list(bottom) + list(top))
    faces = {"bottom": list(bottom), "top": list(top)}
    for i in range(4):
        j = (i + 1) % 4
        faces[i] = [bottom[i], bottom[j], top[j], top[i]]
    for key, pts in faces.items():
        if key in skip:
            continue
        quad(md, pts, sub(centroid(pts), c), tangent, fallback)


def room_shell(builder, materials, lo, hi, cell=0.25):
    """Six gridded walls of an axis-aligned room, all facing the interior.
    materials: dict with keys floor, ceiling, wall -> material index.
    Adds one node per surface; returns nothing."""
    inside = centroid([lo, hi])
    sx, sy, sz = sub(hi, lo)
    nx, ny, nz = (max(1, int(round(s / cell))) for s in (sx, sy, sz))
    surfaces = [
        ("floor", "floor", (lo[0], lo[1], lo[2]), (sx, 0, 0), (0, 0, sz), nx, nz),
        ("ceiling", "ceiling", (lo[0], hi[1], lo[2]), (sx, 0, 0), (0, 0, sz), nx, nz),
        ("wall_back", "wall", (lo[0], lo[1], lo[2]), (sx, 0, 0), (0, sy, 0), nx, ny),
        ("wall_front", "wall", (lo[0], lo[1], hi[2]), (sx, 0, 0), (0, sy, 0), nx, ny),
        ("wall_left", "wall", (lo[0], lo[1], lo[2]), (0, 0, sz), (0, sy, 0), nz, ny),
        ("wall_right", "wall", (hi[0], lo[1], lo[2]), (0, 0, sz), (0, sy, 0), nz, ny),
    ]
    for name, mat, origin, u, v, nu, nv in surfaces:
        md = MeshData()
        centre = add(origin, add(mul(u, 0.5), mul(v, 0.5)))
        grid(md, origin, u, v, nu, nv, facing=sub(inside, centre))
        builder.add_mesh_node(name, [(md, materials[mat])])


# --------------------------------------------------------------------------
# Materials
# --------------------------------------------------------------------------

def _rgba(rgb):
    return [float(rgb[0]), float(rgb[1]), float(rgb[2]), 1.0]


def _r(x, nd=6):
    return round(float(x), nd)


def lambert(name, rgb):
    return {"name": name,
            "pbrMetallicRoughness": {"baseColorFactor": _rgba([_r(c) for c in rgb]),
                                     "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "extensions": {EXT_IOR: {"ior": 1.0}}}


def emitter(name, radiance_rgb, base_rgb=(0.0, 0.0, 0.0)):
    """One-sided emitter with radiance radiance_rgb [W/(m^2 sr)].
    emissiveFactor is normalised to max 1, the rest goes into the strength."""
    k = max(radiance_rgb)
    factor = [_r(c / k) for c in radiance_rgb]
    m = lambert(name, base_rgb)
    m["emissiveFactor"] = factor
    m["extensions"][EXT_EMISSIVE_STRENGTH] = {"emissiveStrength": _r(k)}
    return m


def dielectric(name, rgb, roughness):
    return {"name": name,
            "pbrMetallicRoughness": {"baseColorFactor": _rgba([_r(c) for c in rgb]),
                                     "metallicFactor": 0.0, "roughnessFactor": roughness}}


def metal(name, f0, roughness, anisotropy=None):
    m = {"name": name,
         "pbrMetallicRoughness": {"baseColorFactor": _rgba(f0),
                                  "metallicFactor": 1.0, "roughnessFactor": roughness}}
    if anisotropy is not None:
        m["extensions"] = {EXT_ANISOTROPY: {"anisotropyStrength": anisotropy,
                                            "anisotropyRotation": 0.0}}
    return m


def ward(name, rho_d, rho_s, alpha_x, alpha_y):
    """Ward model via extras; isotropic GGX fallback for other viewers
    (roughness = sqrt(sqrt(ax*ay)) so GGX alpha = geometric mean)."""
    rough = _r(math.sqrt(math.sqrt(alpha_x * alpha_y)), 4)
    return {"name": name,
            "pbrMetallicRoughness": {"baseColorFactor": _rgba(rho_d),
                                     "metallicFactor": 0.0, "roughnessFactor": rough},
            "extras": {"vslcuts": {"model": "ward", "rho_d": list(rho_d),
                                   "rho_s": list(rho_s), "alpha_x": alpha_x,
                                   "alpha_y": alpha_y}}}


# --------------------------------------------------------------------------
# glTF builder
# --------------------------------------------------------------------------

def _f32_bytes(values):
    a = array("f", values)
    if sys.byteorder != "little":
        a.byteswap()
    return a.tobytes()


def _u32_bytes(values):
    a = array("I", values)
    assert a.itemsize == 4
    if sys.byteorder != "little":
        a.byteswap()
    return a.tobytes()


class GltfBuilder:
    def __init__(self, scene_name):
        self.scene_name = scene_name
        self.buffer = bytearray()
        self.buffer_views = []
        self.accessors = []
        self.meshes = []
        self.nodes = []
        self.materials = []
        self.material_by_name = {}
        self.cameras = []
        self.lights = []

    # -- raw data ----------------------------------------------------------
    def _view(self, data, target):
        while len(self.buffer) % 4:
            self.buffer.append(0)
        off = len(self.buffer)
        self.buffer.extend(data)
        self.buffer_views.append({"buffer": 0, "byteOffset": off,
                                  "byteLength": len(data), "target": target})
        return len(self.buffer_views) - 1

    def _vec_accessor(self, vectors, ncomp, with_minmax):
        flat = [c for v in vectors for c in v]
        for c in flat:
            if not math.isfinite(c):
                raise ValueError("non-finite vertex data")
        view = self._view(_f32_bytes(flat), ARRAY_BUFFER)
        acc = {"bufferView": view, "byteOffset": 0, "componentType": FLOAT,
               "count": len(vectors), "type": "VEC%d" % ncomp}
        if with_minmax:
            f = [[to_f32(c) for c in v] for v in vectors]
            acc["min"] = [min(v[i] for v in f) for i in range(ncomp)]
            acc["max"] = [max(v[i] for v in f) for i in range(ncomp)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def _index_accessor(self, indices):
        view = self._view(_u32_bytes(indices), ELEMENT_ARRAY_BUFFER)
        self.accessors.append({"bufferView": view, "byteOffset": 0,
                               "componentType": UNSIGNED_INT, "count": len(indices),
                               "type": "SCALAR", "min": [min(indices)],
                               "max": [max(indices)]})
        return len(self.accessors) - 1

    # -- scene objects -----------------------------------------------------
    def material(self, mat):
        """Add (or reuse, by name) a material dict; returns its index."""
        name = mat["name"]
        if name in self.material_by_name:
            if self.materials[self.material_by_name[name]] != mat:
                raise ValueError("two different materials named %r" % name)
            return self.material_by_name[name]
        self.materials.append(mat)
        self.material_by_name[name] = len(self.materials) - 1
        return len(self.materials) - 1

    def add_mesh_node(self, name, primitives):
        """primitives: list of (MeshData, material index). Geometry is in world
        space, the node has no transform."""
        prims = []
        for md, mat in primitives:
            if not md.indices:
                continue
            attrs = {"POSITION": self._vec_accessor(md.positions, 3, True),
                     "NORMAL": self._vec_accessor(md.normals, 3, False)}
            if md.with_tangents:
                attrs["TANGENT"] = self._vec_accessor(md.tangents, 4, False)
            prims.append({"attributes": attrs, "indices": self._index_accessor(md.indices),
                          "material": mat, "mode": TRIANGLES})
        self.meshes.append({"name": name, "primitives": prims})
        self.nodes.append({"name": name, "mesh": len(self.meshes) - 1})
        return len(self.nodes) - 1

    def add_camera(self, name, position, rotation, yfov_rad, aspect=1.0,
                   znear=0.01, zfar=100.0):
        if self.cameras:
            raise ValueError("exactly one camera per scene")
        self.cameras.append({"name": name, "type": "perspective",
                             "perspective": {"aspectRatio": aspect, "yfov": yfov_rad,
                                             "znear": znear, "zfar": zfar}})
        self.nodes.append({"name": name, "camera": 0,
                           "translation": [float(c) for c in position],
                           "rotation": [float(c) for c in rotation]})

    def add_point_light(self, name, position, color, intensity):
        self.lights.append({"name": name, "type": "point",
                            "color": list(color), "intensity": intensity})
        self.nodes.append({"name": name, "translation": [float(c) for c in position],
                           "extensions": {EXT_LIGHTS: {"light": len(self.lights) - 1}}})

    # -- output ------------------------------------------------------------
    def to_dict(self):
        used = set()
        for m in self.materials:
            used.update(m.get("extensions", {}).keys())
        for n in self.nodes:
            used.update(n.get("extensions", {}).keys())
        doc = {"asset": {"version": "2.0", "generator": GENERATOR},
               "extensionsUsed": sorted(used),
               "scene": 0,
               "scenes": [{"name": self.scene_name,
                           "nodes": list(range(len(self.nodes)))}],
               "nodes": self.nodes,
               "meshes": self.meshes,
               "materials": self.materials,
               "cameras": self.cameras,
               "accessors": self.accessors,
               "bufferViews": self.buffer_views,
               "buffers": [{"byteLength": len(self.buffer),
                            "uri": DATA_URI_PREFIX +
                            base64.b64encode(bytes(self.buffer)).decode("ascii")}]}
        if self.lights:
            doc["extensions"] = {EXT_LIGHTS: {"lights": self.lights}}
        if not doc["extensionsUsed"]:
            del doc["extensionsUsed"]
        return doc

    def write(self, path):
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as f:
            json.dump(self.to_dict(), f, indent=1)
            f.write("\n")
        return path


def look_rotation(yaw_deg=0.0, pitch_deg=0.0):
    """Camera rotation: yaw about +Y (positive turns left, towards -X), then
    pitch about the camera's +X (positive looks up). Identity looks down -Z."""
    qy = quat_axis_angle((0, 1, 0), math.radians(yaw_deg))
    qx = quat_axis_angle((1, 0, 0), math.radians(pitch_deg))
    return tuple(_r(c, 9) for c in quat_mul(qy, qx))


# --------------------------------------------------------------------------
# Scenes
# --------------------------------------------------------------------------

MM = 0.001

# Cove-light strength for glossy_room: radiance = [1, 0.85, 0.6] * strength.
# 250 gives ~240 W (luminance-weighted) and a mean luminance radiance of ~0.3
# over what the camera sees (see --estimate-exposure).
GLOSSY_ROOM_STRENGTH = 250.0


def _mm(p):
    return (p[0] * MM, p[1] * MM, p[2] * MM)


def build_cornell(cb, colours, glossy):
    name = "cornell_glossy" if glossy else "cornell_box"
    b = GltfBuilder(name)
    white = b.material(lambert("cornell_white", colours["white"]))
    red = b.material(lambert("cornell_red", colours["red"]))
    green = b.material(lambert("cornell_green", colours["green"]))
    light = b.material(emitter("cornell_light", colours["light"]))
    q = cb["quads_mm"]
    all_pts = [_mm(p) for k in ("floor", "ceiling", "back", "redwall", "greenwall")
               for quad_pts in q[k] for p in quad_pts]
    lo = tuple(min(p[i] for p in all_pts) for i in range(3))
    hi = tuple(max(p[i] for p in all_pts) for i in range(3))
    inside = centroid([lo, hi])
    report = {}

    floor_mat = white
    if glossy:
        floor_mat = b.material(dielectric("cornell_glossy_floor", colours["white"], 0.3))
    for key, mat in (("floor", floor_mat), ("ceiling", white), ("back", white),
                     ("redwall", red), ("greenwall", green)):
        md = MeshData()
        for quad_pts in q[key]:
            pts = [_mm(p) for p in quad_pts]
            quad(md, pts, sub(inside, centroid(pts)))
        report[key] = md.flipped
        b.add_mesh_node(key, [(md, mat)])

    # luminaire: lowered 0.5 mm below the ceiling, facing down
    md = MeshData()
    for quad_pts in q["luminaire"]:
        pts = [_mm((p[0], p[1] - 0.5, p[2])) for p in quad_pts]
        quad(md, pts, (0.0, -1.0, 0.0))
    report["luminaire"] = md.flipped
    b.add_mesh_node("luminaire", [(md, light)])

    for key in ("smallbox", "largebox"):
        tris = [[_mm(p) for p in t] for t in q[key]]
        c = centroid([p for t in tris for p in t])
        # tangent: vertical (along the box's vertical edges); on the top and
        # bottom faces, where that is impossible, along one horizontal edge
        side = next(t for t in tris if abs(newell_normal(t)[1]) < 1e-9)
        horiz = [sub(side[i], side[j]) for i in range(3) for j in range(3)
                 if i != j and abs(side[i][1] - side[j][1]) < 1e-12]
        fallback = normalize(horiz[0])
        if glossy and key == "largebox":
            mat = b.material(metal("cornell_brushed_metal", [0.9, 0.9, 0.9], 0.3,
                                   anisotropy=0.8))
            md = MeshData(with_tangents=True)
        elif glossy and key == "smallbox":
            mat = b.material(ward("cornell_ward", [0.1, 0.1, 0.1], [0.6, 0.6, 0.6],
                                  0.05, 0.2))
            md = MeshData(with_tangents=True)
        else:
            mat = white
            md = MeshData()
        for t in tris:
            triangle(md, t[0], t[1], t[2], sub(centroid(t), c),
                     tangent=(0.0, 1.0, 0.0), fallback=fallback)
        report[key] = md.flipped
        b.add_mesh_node(key, [(md, mat)])

    cam = cb["camera"]
    # JSON camera looks +z with +y up; glTF cameras look down -Z, so rotate
    # the node 180 degrees about +Y (local -Z -> world +Z, local +X -> world -X).
    assert cam["direction"] == [0, 0, 1] and cam["up"] == [0, 1, 0]
    b.add_camera("camera", _mm(cam["position"]), (0.0, 1.0, 0.0, 0.0),
                 math.radians(cam["vertical_fov_deg"]))
    return b, report


def build_glossy_room(strength):
    b = GltfBuilder("glossy_room")
    X0, X1, Y0, Y1, Z0, Z1 = -2.5, 2.5, 0.0, 2.7, -2.0, 2.0
    wall_rgb = (0.72, 0.70, 0.66)
    mats = {
        "floor": b.material(dielectric("floor_glossy", (0.35, 0.3, 0.25), 0.32)),
        "wall": b.material(lambert("wall_offwhite", wall_rgb)),
        "ceiling": b.material(lambert("ceiling_offwhite", (0.74, 0.73, 0.70))),
    }
    room_shell(b, mats, (X0, Y0, Z0), (X1, Y1, Z1), cell=0.25)

    steel = b.material(metal("brushed_steel", [0.75, 0.75, 0.75], 0.35, anisotropy=0.7))
    carcass_mat = b.material(lambert("carcass_dark", (0.08, 0.08, 0.08)))
    cabinet_mat = b.material(lambert("cabinet_wood", (0.55, 0.45, 0.33)))
    appliance_mat = b.material(lambert("appliance_white", (0.80, 0.80, 0.78)))
    hood_mat = b.material(metal("hood_steel", [0.8, 0.8, 0.8], 0.25))
    ward_mat = b.material(ward("splashback_ward", [0.05, 0.05, 0.05], [0.5, 0.5, 0.5],
                               0.08, 0.25))
    table_mat = b.material(dielectric("table_top_red", (0.4, 0.05, 0.05), 0.2))
    leg_mat = b.material(lambert("table_legs_dark", (0.1, 0.1, 0.1)))

    # --- lower counter run along the back wall (z = -2), x in [-1.8, 1.8]
    cx0, cx1, depth, height = -1.8, 1.8, 0.6, 0.9
    md = MeshData()
    box(md, (cx0, 0.0, Z0), (cx1, 0.86, Z0 + depth - 0.02), skip=("-y", "-z", "+y"))
    b.add_mesh_node("counter_carcass", [(md, carcass_mat)])
    md = MeshData(with_tangents=True)
    T, F = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)  # brushing along x; end faces: vertical
    box(md, (cx0 - 0.02, 0.86, Z0), (cx1 + 0.02, height, Z0 + depth + 0.02),
        skip=("-z",), tangent=T, fallback=F)
    front_z = Z0 + depth - 0.02
    nunits = 6
    w = (cx1 - cx0) / nunits
    for i in range(nunits):
        x0, x1 = cx0 + i * w + 0.003, cx0 + (i + 1) * w - 0.003
        box(md, (x0, 0.66, front_z), (x1, 0.84, front_z + 0.02), skip=("-z",),
            tangent=T, fallback=F)   # drawer front
        box(md, (x0, 0.10, front_z), (x1, 0.655, front_z + 0.02), skip=("-z",),
            tangent=T, fallback=F)   # door
    b.add_mesh_node("counter_steel", [(md, steel)])

    # --- Ward splash-back: a single panel 2 mm in front of the back wall
    md = MeshData(with_tangents=True)
    zs = Z0 + 0.002
    quad(md, [(cx0, height, zs), (cx1, height, zs), (cx1, 1.45, zs), (cx0, 1.45, zs)],
         (0.0, 0.0, 1.0), tangent=T)
    b.add_mesh_node("splashback", [(md, ward_mat)])

    # --- range hood: canopy box + tapered frustum + chimney up to the ceiling
    md = MeshData()
    box(md, (-0.45, 1.55, Z0), (0.45, 1.65, Z0 + 0.52), skip=("-z", "+y"))
    bottom = [(-0.45, 1.65, Z0), (0.45, 1.65, Z0), (0.45, 1.65, Z0 + 0.52),
              (-0.45, 1.65, Z0 + 0.52)]
    top = [(-0.16, 1.95, Z0), (0.16, 1.95, Z0), (0.16, 1.95, Z0 + 0.24),
           (-0.16, 1.95, Z0 + 0.24)]
    frustum(md, bottom, top, skip=("bottom", "top", 0))  # side 0 lies on the wall
    box(md, (-0.16, 1.95, Z0), (0.16, Y1, Z0 + 0.24), skip=("-z", "-y", "+y"))
    b.add_mesh_node("range_hood", [(md, hood_mat)])

    # --- upper cabinets, pantry, fridge, bench (matte)
    md = MeshData()
    box(md, (cx0, 1.45, Z0), (-0.55, 2.15, Z0 + 0.35), skip=("-z",))
    box(md, (0.55, 1.45, Z0), (cx1, 2.15, Z0 + 0.35), skip=("-z",))
    box(md, (X0, 0.0, Z0), (-1.85, 2.2, Z0 + 0.62), skip=("-x", "-y", "-z"))
    box(md, (2.10, 0.0, -0.5), (X1, 0.45, 0.9), skip=("+x", "-y"))
    b.add_mesh_node("cabinets", [(md, cabinet_mat)])
    md = MeshData()
    box(md, (1.85, 0.0, Z0), (X1, 1.9, Z0 + 0.68), skip=("+x", "-y", "-z"))
    b.add_mesh_node("fridge", [(md, appliance_mat)])

    # --- table in the middle: glossy top on four thin legs
    tx0, tx1, tz0, tz1, th = -0.6, 0.6, -0.4, 0.4, 0.72
    md = MeshData()
    box(md, (tx0, th, tz0), (tx1, th + 0.04, tz1))
    b.add_mesh_node("table_top", [(md, table_mat)])
    md = MeshData()
    for lx in (tx0 + 0.05, tx1 - 0.09):
        for lz in (tz0 + 0.05, tz1 - 0.09):
            box(md, (lx, 0.0, lz), (lx + 0.04, th, lz + 0.04), skip=("-y", "+y"))
    b.add_mesh_node("table_legs", [(md, leg_mat)])

    # --- cove light on the front wall (z = +2): shelf, fascia, emissive strip
    md = MeshData()
    box(md, (-1.85, 2.26, 1.86), (1.85, 2.30, Z1 - 0.001), skip=("-z", "+z"))  # shelf
    box(md, (-1.85, 2.20, 1.84), (1.85, 2.42, 1.86))                           # fascia
    b.add_mesh_node("cove_fascia", [(md, b.material(lambert("wall_offwhite", wall_rgb)))])
    strip = {"x": (-1.75, 1.75), "y": 2.3005, "z": (1.89, 1.99)}
    radiance = tuple(c * strength for c in (1.0, 0.85, 0.6))
    md = MeshData()
    (sx0, sx1), sy, (sz0, sz1) = strip["x"], strip["y"], strip["z"]
    quad(md, [(sx0, sy, sz0), (sx1, sy, sz0), (sx1, sy, sz1), (sx0, sy, sz1)],
         (0.0, 1.0, 0.0))
    b.add_mesh_node("cove_light", [(md, b.material(emitter("cove_light", radiance)))])

    b.add_camera("camera", (0.3, 1.6, 1.75), look_rotation(0.0, -9.0),
                 math.radians(55.0))
    info = {"strip": strip, "radiance": radiance,
            "area": (sx1 - sx0) * (sz1 - sz0),
            "room_area": 2 * ((X1 - X0) * (Y1 - Y0) + (X1 - X0) * (Z1 - Z0)
                              + (Y1 - Y0) * (Z1 - Z0)),
            "ceiling_y": Y1, "ceiling_rho": 0.73}
    return b, info


def build_furnace(mirror=False):
    """The white furnace: a closed 2 m cube whose walls emit Le = 1 and reflect rho = 0.5, seen
    from its centre, so every pixel is Le / (1 - rho) = 2. With `mirror`, a perfect mirror
    sphere (metal, F0 = 1, roughness 0: it reflects all light and emits none) stands in the
    lower front corner of the view; the uniform field makes it invisible, so the answer is still
    2 everywhere, but the walls see part of their light through it (issue #28)."""
    b = GltfBuilder("furnace_mirror" if mirror else "furnace")
    m = lambert("furnace_wall", (0.5, 0.5, 0.5))
    m["emissiveFactor"] = [1.0, 1.0, 1.0]
    m["extensions"][EXT_EMISSIVE_STRENGTH] = {"emissiveStrength": 1.0}
    mat = b.material(m)
    md = MeshData()
    box_inward(md, (-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
    b.add_mesh_node("furnace_walls", [(md, mat)])
    if mirror:
        sm = MeshData()
        uv_sphere(sm, (0.3, -0.45, -0.5), 0.45, nu=16, nv=8)
        b.add_mesh_node("mirror_sphere", [(sm, b.material(metal("mirror", (1.0, 1.0, 1.0), 0.0)))])
    b.add_camera("camera", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), math.radians(60.0))
    return b


def build_coat_mirror():
    """A 2 x 2 x 2 m box lit by a ceiling panel, its floor a white plastic with a delta coat
    (roughness 0, ior 1.5) and a perfect mirror sphere standing on it, seen from above: the
    floor's diffuse base sees a good part of its light through the mirror, a path that goes on
    through two lobes of the floor (its coat's reflection and its base's ray onto the mirror;
    issue #28's side paths)."""
    b = GltfBuilder("coat_mirror")
    X, Y, Z = 1.0, 2.0, 1.0
    walls = b.material(lambert("white", (0.7, 0.7, 0.7)))
    floor = b.material(dielectric("floor_coat", (0.85, 0.85, 0.85), 0.0))
    md_w, md_f = MeshData(), MeshData()
    quad(md_f, [(-X, 0.0, -Z), (X, 0.0, -Z), (X, 0.0, Z), (-X, 0.0, Z)], (0.0, 1.0, 0.0))
    lo, hi = (-X, 0.0, -Z), (X, Y, Z)
    for axis in range(3):
        for sign in (1, -1):
            if (axis, sign) != (1, -1):  # the floor is its own
                pts = _box_face_corners(lo, hi, axis, sign)
                quad(md_w, pts, sub(centroid([lo, hi]), centroid(pts)))
    b.add_mesh_node("walls", [(md_w, walls)])
    b.add_mesh_node("floor", [(md_f, floor)])
    md = MeshData()
    quad(md, [(-0.3, Y - 0.002, -0.3), (0.3, Y - 0.002, -0.3), (0.3, Y - 0.002, 0.3), (-0.3, Y - 0.002, 0.3)],
         (0.0, -1.0, 0.0))
    b.add_mesh_node("panel", [(md, b.material(emitter("panel", (20.0, 20.0, 20.0))))])
    md = MeshData()
    uv_sphere(md, (0.15, 0.6, -0.25), 0.6, nu=16, nv=8)
    b.add_mesh_node("mirror_sphere", [(md, b.material(metal("mirror", (0.95, 0.95, 0.95), 0.0)))])
    b.add_camera("camera", (0.0, 1.0, 0.98), look_rotation(0.0, -20.0), math.radians(70.0))
    return b


def box_inward(md, lo, hi):
    """Closed box whose faces point into the box (a room)."""
    inside = centroid([lo, hi])
    for axis in range(3):
        for sign in (1, -1):
            pts = _box_face_corners(lo, hi, axis, sign)
            quad(md, pts, sub(inside, centroid(pts)))


def uv_sphere(md, centre, radius, nu=32, nv=16, uvs=None):
    """Sphere of flat outward-facing triangles (counter-clockwise seen from outside); with a list
    `uvs`, each vertex's TEXCOORD_0 (u around, v from the top) is appended to it."""
    def point(i, j):
        th, ph = math.pi * j / nv, 2.0 * math.pi * i / nu
        n = (math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph))
        return add(centre, mul(n, radius)), (i / nu, j / nv)
    for j in range(nv):
        for i in range(nu):
            quad_pts = [point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)]
            for tri in ((0, 2, 1), (0, 3, 2)):
                pts = [quad_pts[k] for k in tri]
                a, b, c = (q[0] for q in pts)
                fn = cross(sub(b, a), sub(c, a))
                if length(fn) < 1e-12:
                    continue  # degenerate at the poles
                if dot(fn, sub(a, centre)) < 0.0:
                    pts, fn = [pts[0], pts[2], pts[1]], mul(fn, -1.0)
                n = normalize(fn)  # flat: the data/ convention
                md.indices.extend(md.add_vertex(q[0], n) for q in pts)
                if uvs is not None:
                    uvs.extend(q[1] for q in pts)


# Veach's multiple-importance scene (Veach 1997, fig. 9.2), rebuilt: four metal plates of
# increasing smoothness (front = roughest) tilted to mirror four emitting spheres of equal
# power and radii from 0.05 to 0.6 m towards the camera, over a grey floor and back wall. The
# spheres' surfaces also reflect (grey base), so small convex receivers sit next to the light.
VEACH_SPHERE_POWER = 40.0  # W each


def build_veach_mis():
    b = GltfBuilder("veach_mis")
    grey = b.material(lambert("backdrop_grey", (0.4, 0.4, 0.4)))
    md = MeshData()
    quad(md, [(-6.0, 0.0, -5.0), (6.0, 0.0, -5.0), (6.0, 0.0, 4.0), (-6.0, 0.0, 4.0)], (0.0, 1.0, 0.0))
    quad(md, [(-6.0, 0.0, -5.0), (6.0, 0.0, -5.0), (6.0, 8.0, -5.0), (-6.0, 8.0, -5.0)], (0.0, 0.0, 1.0))
    b.add_mesh_node("backdrop", [(md, grey)])
    cam = (0.0, 2.0, 6.0)
    spheres_mean = (0.0, 3.2, -2.5)
    for k, rough in enumerate((0.6, 0.35, 0.2, 0.08)):
        c = (0.0, 0.5 + 0.3 * k, 1.5 - 0.75 * k)
        n = normalize(add(normalize(sub(cam, c)), normalize(sub(spheres_mean, c))))
        u = (1.0, 0.0, 0.0)
        v = normalize(cross(n, u))
        hu, hv = 2.2, 0.3
        corners = [add(c, add(mul(u, su * hu), mul(v, sv * hv)))
                   for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        pm = MeshData()
        quad(pm, corners, n)
        mat = b.material(metal("plate_%d" % k, [0.8, 0.8, 0.8], rough))
        b.add_mesh_node("plate_%d" % k, [(pm, mat)])
    for k, r in enumerate((0.05, 0.12, 0.3, 0.6)):
        sm = MeshData()
        uv_sphere(sm, (-1.5 + 1.0 * k, 3.2, -2.5), r)
        # Power P = pi L 4 pi r^2 for a Lambertian emitting sphere.
        radiance = VEACH_SPHERE_POWER / (4.0 * math.pi * math.pi * r * r)
        mat = b.material(emitter("sphere_light_%d" % k, (radiance, radiance, radiance),
                                 base_rgb=(0.5, 0.5, 0.5)))
        b.add_mesh_node("sphere_%d" % k, [(sm, mat)])
    pitch = math.degrees(math.atan2(1.0 - cam[1], cam[2]))
    b.add_camera("camera", cam, look_rotation(0.0, pitch), math.radians(45.0))
    return b


def build_plane_point():
    b = GltfBuilder("plane_point")
    mat = b.material(lambert("plane_grey", (0.5, 0.5, 0.5)))
    md = MeshData()
    quad(md, [(-2.0, 0.0, -2.0), (2.0, 0.0, -2.0), (2.0, 0.0, 2.0), (-2.0, 0.0, 2.0)],
         (0.0, 1.0, 0.0))
    b.add_mesh_node("plane", [(md, mat)])
    b.add_point_light("point_light", (0.0, 1.0, 0.0), [1.0, 1.0, 1.0], 10.0)
    b.add_camera("camera", (0.0, 3.0, 0.0), look_rotation(0.0, -90.0), math.radians(60.0))
    return b


def build_two_plates():
    b = GltfBuilder("two_plates")
    mat = b.material(lambert("plate_grey", (0.5, 0.5, 0.5)))
    for name, y, facing in (("plate_lower", 0.0, 1.0), ("plate_upper", 0.5, -1.0)):
        md = MeshData()
        quad(md, [(-0.5, y, -0.5), (0.5, y, -0.5), (0.5, y, 0.5), (-0.5, y, 0.5)],
             (0.0, facing, 0.0))
        b.add_mesh_node(name, [(md, mat)])
    b.add_point_light("point_light", (0.0, 0.25, 0.0), [1.0, 1.0, 1.0], 5.0)
    pitch = -math.degrees(math.atan2(0.4, 1.0))  # aim at the plate centre
    b.add_camera("camera", (0.0, 0.4, 1.0), look_rotation(0.0, pitch), math.radians(50.0))
    return b


# --------------------------------------------------------------------------
# Reading back + validation
# --------------------------------------------------------------------------

COMP_FMT = {FLOAT: ("f", 4), UNSIGNED_INT: ("I", 4), UNSIGNED_SHORT: ("H", 2)}
TYPE_N = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def load_gltf(path):
    with open(path) as f:
        doc = json.load(f)
    bufs = []
    for buf in doc["buffers"]:
        uri = buf["uri"]
        assert uri.startswith(DATA_URI_PREFIX), "buffer must be an embedded data URI"
        data = base64.b64decode(uri[len(DATA_URI_PREFIX):], validate=True)
        assert len(data) == buf["byteLength"], "buffer byteLength mismatch"
        bufs.append(data)
    return doc, bufs


def read_accessor(doc, bufs, idx):
    acc = doc["accessors"][idx]
    view = doc["bufferViews"][acc["bufferView"]]
    fmt, size = COMP_FMT[acc["componentType"]]
    n = TYPE_N[acc["type"]]
    stride = view.get("byteStride", size * n)
    assert stride == size * n, "interleaved data not expected"
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    nbytes = acc["count"] * size * n
    assert acc.get("byteOffset", 0) + nbytes <= view["byteLength"], "accessor overruns view"
    assert view.get("byteOffset", 0) + view["byteLength"] <= len(bufs[view["buffer"]])
    assert start % size == 0, "misaligned accessor"
    vals = struct.unpack_from("<%d%s" % (acc["count"] * n, fmt), bufs[view["buffer"]], start)
    if n == 1:
        return list(vals)
    return [tuple(vals[i:i + n]) for i in range(0, len(vals), n)]


def is_emissive(mat):
    ef = mat.get("emissiveFactor", [0, 0, 0])
    k = mat.get("extensions", {}).get(EXT_EMISSIVE_STRENGTH, {}).get("emissiveStrength", 1.0)
    return max(ef) * k > 0.0


def validate(path):
    """Validate a written file; returns (doc, triangle list) for ray tests.
    triangle list entries: (p0, p1, p2, geometric normal, node name, emissive)."""
    doc, bufs = load_gltf(path)
    assert doc["asset"]["version"] == "2.0"
    assert doc["asset"]["generator"] == GENERATOR
    assert doc["scene"] == 0 and len(doc["scenes"]) >= 1
    scene_nodes = doc["scenes"][0]["nodes"]
    assert sorted(scene_nodes) == list(range(len(doc["nodes"])))
    # extensions
    used = set()
    for m in doc.get("materials", []):
        used.update(m.get("extensions", {}).keys())
    for n in doc["nodes"]:
        used.update(n.get("extensions", {}).keys())
    used.update(doc.get("extensions", {}).keys())
    assert used == set(doc.get("extensionsUsed", [])), (used, doc.get("extensionsUsed"))
    # camera
    cam_nodes = [n for n in doc["nodes"] if "camera" in n]
    assert len(cam_nodes) == 1 and len(doc["cameras"]) == 1, "exactly one camera"
    persp = doc["cameras"][0]["perspective"]
    assert doc["cameras"][0]["type"] == "perspective"
    assert 0 < persp["yfov"] < math.pi and persp["aspectRatio"] == 1.0
    q = cam_nodes[0]["rotation"]
    assert abs(math.sqrt(sum(c * c for c in q)) - 1.0) < 1e-6, "camera quaternion not unit"
    # materials
    for m in doc["materials"]:
        pbr = m["pbrMetallicRoughness"]
        assert len(pbr["baseColorFactor"]) == 4
        assert all(0.0 <= c <= 1.0 for c in pbr["baseColorFactor"])
        assert 0.0 <= pbr["metallicFactor"] <= 1.0 and 0.0 <= pbr["roughnessFactor"] <= 1.0
        assert all(0.0 <= c <= 1.0 for c in m.get("emissiveFactor", [0, 0, 0]))
        if EXT_ANISOTROPY in m.get("extensions", {}):
            assert m["extensions"][EXT_ANISOTROPY]["anisotropyRotation"] == 0.0
    tris = []
    nbad_normal = 0
    for node in doc["nodes"]:
        if "mesh" not in node:
            continue
        assert not any(k in node for k in ("translation", "rotation", "scale", "matrix"))
        mesh = doc["meshes"][node["mesh"]]
        for prim in mesh["primitives"]:
            assert prim.get("mode", 4) == TRIANGLES
            mat = doc["materials"][prim["material"]]
            attrs = prim["attributes"]
            pos_acc = doc["accessors"][attrs["POSITION"]]
            assert pos_acc["componentType"] == FLOAT and pos_acc["type"] == "VEC3"
            P = read_accessor(doc, bufs, attrs["POSITION"])
            N = read_accessor(doc, bufs, attrs["NORMAL"])
            I = read_accessor(doc, bufs, prim["indices"])
            idx_acc = doc["accessors"][prim["indices"]]
            assert idx_acc["componentType"] in (UNSIGNED_INT, UNSIGNED_SHORT)
            assert idx_acc["type"] == "SCALAR"
            assert len(N) == len(P) and len(I) % 3 == 0 and len(I) > 0
            assert all(0 <= i < len(P) for i in I), "index out of range"
            assert pos_acc["min"] == [min(p[i] for p in P) for i in range(3)], "POSITION min"
            assert pos_acc["max"] == [max(p[i] for p in P) for i in range(3)], "POSITION max"
            for v in P + N:
                assert all(math.isfinite(c) for c in v), "NaN/inf"
            for n in N:
                assert abs(length(n) - 1.0) < 1e-5, "normal not unit"
            needs_tangent = (EXT_ANISOTROPY in mat.get("extensions", {})
                             or mat.get("extras", {}).get("vslcuts", {}).get("model") == "ward")
            Tg = None
            if needs_tangent:
                assert "TANGENT" in attrs, "anisotropic material without TANGENT"
            if "TANGENT" in attrs:
                Tg = read_accessor(doc, bufs, attrs["TANGENT"])
                assert len(Tg) == len(P)
                for t, n in zip(Tg, N):
                    assert t[3] == 1.0 and abs(length(t[:3]) - 1.0) < 1e-5
                    assert abs(dot(t[:3], n)) < 1e-5, "tangent not orthogonal to normal"
            emissive = is_emissive(mat)
            for k in range(0, len(I), 3):
                a, bb, c = P[I[k]], P[I[k + 1]], P[I[k + 2]]
                ng = cross(sub(bb, a), sub(c, a))
                area2 = length(ng)
                assert area2 > 1e-12, "degenerate triangle"
                ng = mul(ng, 1.0 / area2)
                for vi in I[k:k + 3]:
                    if dot(ng, N[vi]) < 1.0 - 1e-5:
                        nbad_normal += 1
                tris.append((a, bb, c, ng, node["name"], emissive))
    assert nbad_normal == 0, "%d vertex normals disagree with the winding" % nbad_normal
    return doc, tris


# --------------------------------------------------------------------------
# Ray casting (BVH) for visibility checks
# --------------------------------------------------------------------------

class BVH:
    LEAF = 4

    def __init__(self, tris):
        self.tris = tris
        self.nodes = []  # [bmin, bmax, left, right, start, count]
        self.order = list(range(len(tris)))
        cents = [centroid(t[:3]) for t in tris]
        boxes = [(tuple(min(t[k][i] for k in range(3)) for i in range(3)),
                  tuple(max(t[k][i] for k in range(3)) for i in range(3))) for t in tris]
        self._build(0, len(tris), cents, boxes)

    def _build(self, start, end, cents, boxes):
        ids = self.order[start:end]
        bmin = tuple(min(boxes[i][0][a] for i in ids) for a in range(3))
        bmax = tuple(max(boxes[i][1][a] for i in ids) for a in range(3))
        node = [bmin, bmax, -1, -1, start, end - start]
        me = len(self.nodes)
        self.nodes.append(node)
        if end - start <= self.LEAF:
            return me
        cmin = [min(cents[i][a] for i in ids) for a in range(3)]
        cmax = [max(cents[i][a] for i in ids) for a in range(3)]
        axis = max(range(3), key=lambda a: cmax[a] - cmin[a])
        ids.sort(key=lambda i: cents[i][axis])
        self.order[start:end] = ids
        mid = (start + end) // 2
        node[2] = self._build(start, mid, cents, boxes)
        node[3] = self._build(mid, end, cents, boxes)
        node[5] = 0
        return me

    @staticmethod
    def _hit_box(bmin, bmax, o, inv, tmax):
        t0, t1 = 0.0, tmax
        for a in range(3):
            ta = (bmin[a] - o[a]) * inv[a]
            tb = (bmax[a] - o[a]) * inv[a]
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
            if t0 > t1:
                return False
        return True

    @staticmethod
    def _hit_tri(t, o, d):
        e1 = sub(t[1], t[0])
        e2 = sub(t[2], t[0])
        pv = cross(d, e2)
        det = dot(e1, pv)
        if abs(det) < 1e-14:
            return None
        inv = 1.0 / det
        tv = sub(o, t[0])
        u = dot(tv, pv) * inv
        if u < 0.0 or u > 1.0:
            return None
        qv = cross(tv, e1)
        v = dot(d, qv) * inv
        if v < 0.0 or u + v > 1.0:
            return None
        dist = dot(e2, qv) * inv
        return dist if dist > 1e-7 else None

    def intersect(self, o, d, tmax=1e30):
        inv = tuple(1.0 / c if c != 0.0 else 1e30 for c in d)
        best, best_t = None, tmax
        stack = [0]
        while stack:
            n = self.nodes[stack.pop()]
            if not self._hit_box(n[0], n[1], o, inv, best_t):
                continue
            if n[5]:
                for k in range(n[4], n[4] + n[5]):
                    ti = self.order[k]
                    h = self._hit_tri(self.tris[ti], o, d)
                    if h is not None and h < best_t:
                        best, best_t = ti, h
            else:
                stack.append(n[2])
                stack.append(n[3])
        return best, best_t


def camera_of(doc):
    node = next(n for n in doc["nodes"] if "camera" in n)
    persp = doc["cameras"][node["camera"]]["perspective"]
    q = tuple(node.get("rotation", [0, 0, 0, 1]))
    o = tuple(node.get("translation", [0, 0, 0]))
    return (o, quat_rotate(q, (0, 0, -1)), quat_rotate(q, (1, 0, 0)),
            quat_rotate(q, (0, 1, 0)), persp["yfov"], persp["aspectRatio"])


def camera_rays(doc, res):
    o, fwd, right, up, yfov, aspect = camera_of(doc)
    th = math.tan(0.5 * yfov)
    for j in range(res):
        for i in range(res):
            sx = (2.0 * (i + 0.5) / res - 1.0) * th * aspect
            sy = (1.0 - 2.0 * (j + 0.5) / res) * th
            yield i, j, sx, o, normalize(add(fwd, add(mul(right, sx), mul(up, sy))))


def visibility_test(name, doc, tris, res=64, closed=False, allow_emitter=True):
    bvh = BVH(tris)
    counts, miss, back, emit = {}, 0, 0, 0
    ndc_x = {}
    for i, j, sx, o, d in camera_rays(doc, res):
        ti, _ = bvh.intersect(o, d)
        if ti is None:
            miss += 1
            continue
        t = tris[ti]
        counts[t[4]] = counts.get(t[4], 0) + 1
        ndc_x.setdefault(t[4], []).append(sx)
        if dot(t[3], d) > 0.0:
            back += 1
        if t[5]:
            emit += 1
    total = res * res
    print("  visibility %s (%dx%d rays): emitter first-hits %d, misses %d, back-face hits %d"
          % (name, res, res, emit, miss, back))
    print("    first hits per node: " + ", ".join(
        "%s %d" % kv for kv in sorted(counts.items(), key=lambda kv: -kv[1])))
    assert back == 0, "camera sees back faces: winding problem"
    if closed:
        assert miss == 0, "rays escape a closed room"
    if not allow_emitter:
        assert emit == 0, "camera sees the emitter directly"
    mean_x = {k: sum(v) / len(v) for k, v in ndc_x.items()}
    return bvh, counts, mean_x, total


def camera_inside_check(doc, tris, bvh):
    """Camera inside a closed room and not inside any object: the first hit of
    rays in all 26 directions must be a front face."""
    o = camera_of(doc)[0]
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if dx == dy == dz == 0:
                    continue
                d = normalize((dx + 0.01 * dy, dy + 0.013 * dz, dz + 0.017 * dx))
                ti, _ = bvh.intersect(o, d)
                assert ti is not None, "camera not enclosed"
                assert dot(tris[ti][3], d) < 0.0, "camera inside an object (%s)" % tris[ti][4]


def direct_lit_fraction(doc, tris, bvh, strip, res=32, samples=8):
    """Fraction of camera-visible points that see any part of the (upward
    facing) strip directly."""
    rng = random.Random(1)
    lit = 0
    n = 0
    for i, j, sx, o, d in camera_rays(doc, res):
        ti, t = bvh.intersect(o, d)
        if ti is None:
            continue
        n += 1
        p = add(o, mul(d, t))
        if p[1] <= strip["y"]:
            continue  # below the emitting side of the one-sided strip
        p = add(p, mul(tris[ti][3], 1e-5))
        for _ in range(samples):
            q = (rng.uniform(*strip["x"]), strip["y"], rng.uniform(*strip["z"]))
            v = sub(q, p)
            dist = length(v)
            hit, th = bvh.intersect(p, mul(v, 1.0 / dist), dist * (1 - 1e-6))
            if hit is None or tris[hit][5]:
                lit += 1
                break
    return lit / max(n, 1)


def ceiling_direct_radiance(info):
    """Direct-only radiance of the Lambertian ceiling straight above the strip
    centre (midpoint quadrature over the strip)."""
    (x0, x1), y, (z0, z1) = info["strip"]["x"], info["strip"]["y"], info["strip"]["z"]
    p = (0.5 * (x0 + x1), info["ceiling_y"], 0.5 * (z0 + z1))
    nx, nz = 400, 20
    dA = (x1 - x0) * (z1 - z0) / (nx * nz)
    g = 0.0
    for i in range(nx):
        for k in range(nz):
            q = (x0 + (i + 0.5) * (x1 - x0) / nx, y, z0 + (k + 0.5) * (z1 - z0) / nz)
            v = sub(p, q)
            r2 = dot(v, v)
            c = v[1] / math.sqrt(r2)          # cos at the strip (+y) and ceiling (-y)
            g += c * c / r2 * dA
    return [info["ceiling_rho"] / math.pi * L * g for L in info["radiance"]]


def photon_estimate(tris, doc, info, nphotons=40000):
    """Crude light tracing with every surface treated as Lambertian (metals
    and dielectrics use the luminance of baseColor as albedo). Returns the
    mean outgoing luminance radiance rho*E/pi per node, and the average of
    the per-triangle estimate over the camera's first hits. Only an exposure
    sanity check (run with --estimate-exposure)."""
    bvh = BVH(tris)
    rng = random.Random(7)
    albedo = {}
    for node in doc["nodes"]:
        if "mesh" in node:
            prim = doc["meshes"][node["mesh"]]["primitives"][0]
            m = doc["materials"][prim["material"]]
            albedo[node["name"]] = luminance_rec709(
                m["pbrMetallicRoughness"]["baseColorFactor"][:3])
    tri_area = [0.5 * length(cross(sub(t[1], t[0]), sub(t[2], t[0]))) for t in tris]
    phi = math.pi * info["area"] * luminance_rec709(info["radiance"])
    flux = [0.0] * len(tris)
    (x0, x1), y, (z0, z1) = info["strip"]["x"], info["strip"]["y"], info["strip"]["z"]
    for _ in range(nphotons):
        o = (rng.uniform(x0, x1), y + 1e-6, rng.uniform(z0, z1))
        n = (0.0, 1.0, 0.0)
        w = phi / nphotons
        for _bounce in range(50):
            r1, r2 = rng.random(), rng.random()      # cosine-weighted about n
            a = (1.0, 0.0, 0.0) if abs(n[0]) < 0.9 else (0.0, 1.0, 0.0)
            tu = normalize(cross(a, n))
            tv = cross(n, tu)
            rr, ph = math.sqrt(r1), 2 * math.pi * r2
            d = add(add(mul(tu, rr * math.cos(ph)), mul(tv, rr * math.sin(ph))),
                    mul(n, math.sqrt(max(0.0, 1 - r1))))
            ti, t = bvh.intersect(o, d)
            if ti is None:
                break
            tri = tris[ti]
            flux[ti] += w
            rho = 0.0 if tri[5] else albedo[tri[4]]
            if rng.random() >= rho:
                break
            n = tri[3] if dot(tri[3], d) < 0 else mul(tri[3], -1.0)
            o = add(add(o, mul(d, t)), mul(n, 1e-6))
    rad_tri = [0.0 if t[5] else albedo[t[4]] * f / (math.pi * a)
               for t, f, a in zip(tris, flux, tri_area)]
    per_node_flux, per_node_area = {}, {}
    for t, f, a in zip(tris, flux, tri_area):
        per_node_flux[t[4]] = per_node_flux.get(t[4], 0.0) + f
        per_node_area[t[4]] = per_node_area.get(t[4], 0.0) + a
    per_node = {k: albedo[k] * per_node_flux[k] / (math.pi * per_node_area[k])
                for k in per_node_area}
    seen = []
    for i, j, sx, o, d in camera_rays(doc, 32):
        ti, _ = bvh.intersect(o, d)
        if ti is not None:
            seen.append(rad_tri[ti])
    return per_node, sum(seen) / len(seen)


# --------------------------------------------------------------------------
# Two-plates reference value (small radiosity solve)
# --------------------------------------------------------------------------

def two_plates_reference(rho=0.5, intensity=5.0, h=0.25, sep=0.5, n=24):
    """Radiance at the centre of the lower plate: direct term and the full
    diffuse interreflection (n x n patches per plate, midpoint form factors)."""
    c = [(-0.5 + (i + 0.5) / n, -0.5 + (k + 0.5) / n) for i in range(n) for k in range(n)]
    dA = 1.0 / (n * n)

    def direct(x, z):
        d2 = x * x + z * z + h * h
        return rho / math.pi * intensity * h / d2 ** 1.5

    L0 = [direct(x, z) for x, z in c]          # both plates are symmetric
    # kernel between a patch on one plate and a patch on the other
    K = [[sep * sep / ((xa - xb) ** 2 + (za - zb) ** 2 + sep * sep) ** 2 * dA
          for (xb, zb) in c] for (xa, za) in c]
    L = L0[:]
    for _ in range(30):   # contraction factor ~0.3 per iteration
        L = [L0[a] + rho / math.pi * sum(K[a][b] * L[b] for b in range(len(c)))
             for a in range(len(c))]
    centre_gather = sum(sep * sep / (x * x + z * z + sep * sep) ** 2 * dA * L[b]
                        for b, (x, z) in enumerate(c))
    return direct(0.0, 0.0), direct(0.0, 0.0) + rho / math.pi * centre_gather


# --------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------

def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("cornell_json", nargs="?", default=DEFAULT_CORNELL_JSON,
                    help="path to cornell_box_data.json (default: %(default)s)")
    ap.add_argument("--estimate-exposure", action="store_true",
                    help="run a slow light-tracing estimate for glossy_room")
    args = ap.parse_args()

    with open(args.cornell_json) as f:
        cb = json.load(f)
    col = cornell_colours(cb)
    approx = cb["common_rgb_approximations"]["tungsten_bitterli"]
    print("Cornell spectra -> linear sRGB (CIE 1931 Wyman fit, illuminant E over %g-%g nm,"
          " white balanced to E)" % col["range_nm"])
    print("  perfect reflector: XYZ = (%.4f, %.4f, %.4f), raw sRGB = (%.4f, %.4f, %.4f)"
          % (col["white_xyz_E"] + col["white_rgb_raw"]))
    print("  %-6s %-30s %-24s" % ("", "spectral (clamped [0,0.99])", "common approximation"))
    for k in ("white", "red", "green"):
        print("  %-6s [%.4f, %.4f, %.4f]%9s[%s]" % ((k,) + tuple(col[k]) + ("",
              ", ".join("%g" % c for c in approx[k]))))
    print("  %-6s [%.3f, %.3f, %.3f]%6s[%s]  (Y = %.4f for both; spectral scale %.4f)" % (
        ("light",) + tuple(col["light"]) + ("",) + (", ".join("%g" % c for c in approx["light_radiance"]),)
        + (col["light_target_Y"], col["light_scale"])))

    outputs = []
    for glossy in (False, True):
        b, rep = build_cornell(cb, col, glossy)
        path = b.write(os.path.join(DATA_DIR, b.scene_name + ".gltf"))
        outputs.append((path, "cornell"))
        if not glossy:
            print("  winding flips applied to the Cornell input (polygons reversed): "
                  + ", ".join("%s %d" % kv for kv in rep.items()))

    b, room_info = build_glossy_room(GLOSSY_ROOM_STRENGTH)
    outputs.append((b.write(os.path.join(DATA_DIR, "glossy_room.gltf")), "room"))
    outputs.append((build_veach_mis().write(os.path.join(DATA_DIR, "veach_mis.gltf")), "open"))
    outputs.append((build_furnace().write(os.path.join(TEST_DATA_DIR, "furnace.gltf")), "furnace"))
    outputs.append((build_furnace(mirror=True).write(os.path.join(TEST_DATA_DIR, "furnace_mirror.gltf")),
                    "furnace"))
    outputs.append((build_coat_mirror().write(os.path.join(TEST_DATA_DIR, "coat_mirror.gltf")), "open"))
    outputs.append((build_plane_point().write(os.path.join(TEST_DATA_DIR, "plane_point.gltf")),
                    "open"))
    outputs.append((build_two_plates().write(os.path.join(TEST_DATA_DIR, "two_plates.gltf")),
                    "open"))

    print("\nValidation:")
    for path, kind in outputs:
        doc, tris = validate(path)
        rel = os.path.relpath(path, os.path.join(SCRIPT_DIR, ".."))
        print("%s: OK, %d triangles, %d materials, %d KiB, extensions %s" % (
            rel, len(tris), len(doc["materials"]), os.path.getsize(path) // 1024,
            doc.get("extensionsUsed", [])))
        if kind == "cornell":
            bvh, counts, mean_x, _ = visibility_test(os.path.basename(path), doc, tris)
            assert mean_x["redwall"] < 0.0 < mean_x["greenwall"], "red wall must be on the left"
            print("    red wall mean image x %.2f (left), green wall %.2f (right)"
                  % (mean_x["redwall"], mean_x["greenwall"]))
        elif kind == "room":
            bvh, counts, _, _ = visibility_test("glossy_room", doc, tris, closed=True,
                                                allow_emitter=False)
            camera_inside_check(doc, tris, bvh)
            print("    camera inside the room and outside every object: OK")
            print("    no emitter visible from the camera: OK")
            frac = direct_lit_fraction(doc, tris, bvh, room_info["strip"])
            print("    fraction of visible points lit directly by the strip: %.3f" % frac)
            L = room_info["radiance"]
            A = room_info["area"]
            P = [math.pi * A * c for c in L]
            print("    cove strip %.2f m^2, radiance [%.0f, %.1f, %.0f] W/(m^2 sr), power "
                  "[%.0f, %.0f, %.0f] W (luminance-weighted %.0f W)"
                  % ((A,) + tuple(L) + tuple(P) + (luminance_rec709(P),)))
            cd = ceiling_direct_radiance(room_info)
            print("    ceiling radiance right above the strip (direct only): [%.1f, %.1f, %.1f]"
                  % tuple(cd))
            if args.estimate_exposure:
                est, seen = photon_estimate(tris, doc, room_info)
                print("    light-tracing estimate of mean luminance radiance per node:")
                for k, v in sorted(est.items()):
                    print("      %-16s %.3f" % (k, v))
                print("    mean luminance radiance over the camera's first hits "
                      "(diffuse proxy): %.3f" % seen)
            else:
                print("    (run with --estimate-exposure for a light-tracing exposure check)")
        elif kind == "furnace":
            visibility_test("furnace", doc, tris, closed=True)
            bvh = BVH(tris)
            camera_inside_check(doc, tris, bvh)
        else:
            visibility_test(os.path.basename(path), doc, tris, res=32)

    d, full = two_plates_reference()
    print("\ntwo_plates reference, centre of lower plate: direct %.4f, with interreflection %.4f"
          % (d, full))
    print("plane_point reference, plane centre: %.4f" % (0.5 / math.pi * 10.0))


if __name__ == "__main__":
    main()
