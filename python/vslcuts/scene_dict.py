"""Scenes from Python dicts and NumPy arrays (vslcuts.load_dict), in the spirit of Mitsuba 3's
mi.load_dict. The dict becomes a glTF document, which the renderer's one glTF loader reads, so a
dict scene and the same scene written as glTF are the same scene: every check, unit and
convention of the loader applies to both.

    scene = vslcuts.load_dict({
        "meshes": [{"positions": P, "indices": I, "material": "white"}],   # (N, 3), (M, 3)
        "materials": {"white": {"base_color": (0.8, 0.8, 0.8), "roughness": 1.0}},
        "lights": [{"type": "point", "position": (0, 2, 0), "intensity": 10.0}],
        "camera": vslcuts.Camera((0, 1, 4), (0, 1, 0)),
    })

Meshes: positions (N, 3), indices (M, 3) or (3M,) of vertex numbers, optional normals (N, 3)
and uvs (N, 2), and a material name (default: a grey Lambertian). Materials are glTF
metallic-roughness: base_color, metallic (0), roughness (1), ior (1.5; 1.0 gives a pure
Lambertian without the specular layer), transmission (0), emission (radiance RGB in
W/(m^2 sr), 0), double_sided (False). Lights as KHR_lights_punctual: point (position, W/sr),
spot (position, direction, inner_cone_degrees 0, outer_cone_degrees 45), directional
(direction, lux); each with color (1, 1, 1) and intensity (1). The camera is a vslcuts.Camera
or a dict of its arguments (or of Camera.from_matrix's: matrix, yfov_degrees, aspect_ratio); environment a uniform radiance (R, G, B). Unknown keys are an
error that names them."""
import base64
import json
import math
import os
import tempfile

import numpy as np

_TOP = {"meshes", "materials", "lights", "camera", "environment", "name"}
_MESH = {"positions", "indices", "normals", "uvs", "material"}
_MATERIAL = {"base_color", "metallic", "roughness", "ior", "transmission", "emission", "double_sided"}
_LIGHT = {"point": {"type", "position", "color", "intensity", "name"},
          "spot": {"type", "position", "direction", "color", "intensity", "inner_cone_degrees", "outer_cone_degrees",
                   "name"},
          "directional": {"type", "direction", "color", "intensity", "name"}}


def _unknown(where, keys, allowed):
    extra = sorted(set(keys) - allowed)
    if extra:
        raise ValueError("load_dict(): %s: unknown key%s %s (known: %s)" % (
            where, "s" if len(extra) > 1 else "", ", ".join(map(repr, extra)), ", ".join(sorted(allowed))))


def _vec(where, v, n):
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError("load_dict(): %s must be %d finite numbers, got %r" % (where, n, v))
    return [float(x) for x in a]


def _number(where, v, lo=-math.inf, hi=math.inf):
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise TypeError("load_dict(): %s must be a number, not %s" % (where, type(v).__name__)) from None
    if not (math.isfinite(x) and lo <= x <= hi):
        raise ValueError("load_dict(): %s must be a finite number in [%g, %g], got %r" % (where, lo, hi, v))
    return x


def _quaternion_to(d):
    """The rotation (x, y, z, w) taking glTF's light axis -Z onto the unit vector d."""
    a = np.array([0.0, 0.0, -1.0])
    c, w = np.cross(a, d), 1.0 + float(np.dot(a, d))
    if w < 1e-12:  # d = +Z: half a turn about X
        return [1.0, 0.0, 0.0, 0.0]
    q = np.array([c[0], c[1], c[2], w])
    return [float(x) for x in q / np.linalg.norm(q)]


class _Buffer:
    def __init__(self):
        self.data = bytearray()
        self.views, self.accessors = [], []

    def add(self, array, fmt, gltf_type, component, target=None, bounds=False):
        while len(self.data) % 4:
            self.data.append(0)
        raw = np.ascontiguousarray(array).astype("<" + fmt).tobytes()
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if target:
            view["target"] = target
        self.data.extend(raw)
        self.views.append(view)
        acc = {"bufferView": len(self.views) - 1, "componentType": component, "count": int(array.shape[0]),
               "type": gltf_type}
        if bounds:
            acc["min"] = [float(x) for x in array.min(axis=0)]
            acc["max"] = [float(x) for x in array.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def to_gltf(d, buffer_uri=None):
    """The glTF document (a dict) of a scene dict, and its buffer's bytes: the buffer is a base64
    data URI in the document, or with buffer_uri given, a file of that name the caller writes."""
    if not isinstance(d, dict):
        raise TypeError("load_dict(): a dict, not %s" % type(d).__name__)
    _unknown("the scene", d.keys(), _TOP)
    buf = _Buffer()
    doc = {"asset": {"version": "2.0", "generator": "vslcuts.load_dict"}, "scene": 0, "nodes": [], "meshes": [],
           "materials": []}
    used = set()
    names = {}
    for name, m in (d.get("materials") or {}).items():
        where = "material %r" % name
        if not isinstance(m, dict):
            raise TypeError("load_dict(): %s must be a dict" % where)
        _unknown(where, m.keys(), _MATERIAL)
        pbr = {"baseColorFactor": _vec(where + " base_color", m.get("base_color", (0.8, 0.8, 0.8)), 3) + [1.0],
               "metallicFactor": _number(where + " metallic", m.get("metallic", 0.0), 0, 1),
               "roughnessFactor": _number(where + " roughness", m.get("roughness", 1.0), 0, 1)}
        mat = {"name": str(name), "pbrMetallicRoughness": pbr, "doubleSided": bool(m.get("double_sided", False))}
        ext = {}
        if "ior" in m:
            ext["KHR_materials_ior"] = {"ior": _number(where + " ior", m["ior"], 1.0, 10.0)}
        if m.get("transmission", 0):
            ext["KHR_materials_transmission"] = {"transmissionFactor": _number(where + " transmission",
                                                                               m["transmission"], 0, 1)}
        e = _vec(where + " emission", m.get("emission", (0, 0, 0)), 3)
        if min(e) < 0:
            raise ValueError("load_dict(): %s emission must be >= 0, got %r" % (where, e))
        if max(e) > 0:
            k = max(e)
            mat["emissiveFactor"] = [c / k for c in e]
            if k != 1.0:
                ext["KHR_materials_emissive_strength"] = {"emissiveStrength": k}
        if ext:
            mat["extensions"] = ext
            used.update(ext)
        names[name] = len(doc["materials"])
        doc["materials"].append(mat)
    meshes = d.get("meshes") or []
    for i, mesh in enumerate(meshes):
        where = "mesh %d" % i
        if not isinstance(mesh, dict):
            raise TypeError("load_dict(): %s must be a dict" % where)
        _unknown(where, mesh.keys(), _MESH)
        if "positions" not in mesh or "indices" not in mesh:
            raise ValueError("load_dict(): %s needs positions and indices" % where)
        p = np.asarray(mesh["positions"], dtype=np.float32)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0:
            raise ValueError("load_dict(): %s positions must be an (N, 3) array, got shape %s" % (where, p.shape))
        idx = np.asarray(mesh["indices"])
        if idx.dtype.kind not in "iu":
            raise TypeError("load_dict(): %s indices must be integers, not %s" % (where, idx.dtype))
        idx = idx.reshape(-1)
        if idx.size == 0 or idx.size % 3 or idx.min() < 0 or idx.max() >= p.shape[0]:
            raise ValueError("load_dict(): %s indices must be triangles (a multiple of 3) of vertices 0..%d"
                             % (where, p.shape[0] - 1))
        attrs = {"POSITION": buf.add(p, "f4", "VEC3", 5126, 34962, bounds=True)}
        for key, gl, width in (("normals", "NORMAL", 3), ("uvs", "TEXCOORD_0", 2)):
            if key in mesh and mesh[key] is not None:
                a = np.asarray(mesh[key], dtype=np.float32)
                if a.shape != (p.shape[0], width):
                    raise ValueError("load_dict(): %s %s must be an (%d, %d) array, got shape %s"
                                     % (where, key, p.shape[0], width, a.shape))
                attrs[gl] = buf.add(a, "f4", "VEC%d" % width, 5126, 34962)
        prim = {"attributes": attrs, "indices": buf.add(idx.astype(np.uint32), "u4", "SCALAR", 5125, 34963),
                "mode": 4}
        if "material" in mesh and mesh["material"] is not None:
            if mesh["material"] not in names:
                raise ValueError("load_dict(): %s names the material %r, which is not in materials (%s)"
                                 % (where, mesh["material"], ", ".join(map(repr, names)) or "none"))
            prim["material"] = names[mesh["material"]]
        doc["meshes"].append({"name": "mesh%d" % i, "primitives": [prim]})
        doc["nodes"].append({"name": "mesh%d" % i, "mesh": len(doc["meshes"]) - 1})
    lights = []
    for i, light in enumerate(d.get("lights") or []):
        where = "light %d" % i
        kind = light.get("type") if isinstance(light, dict) else None
        if kind not in _LIGHT:
            raise ValueError("load_dict(): %s type must be point, spot or directional, got %r" % (where, kind))
        _unknown(where, light.keys(), _LIGHT[kind])
        gl = {"type": kind, "color": _vec(where + " color", light.get("color", (1, 1, 1)), 3),
              "intensity": _number(where + " intensity", light.get("intensity", 1.0), 0)}
        node = {"name": str(light.get("name", "light%d" % i)), "extensions": {"KHR_lights_punctual": {"light": i}}}
        if kind != "directional":
            node["translation"] = _vec(where + " position", light.get("position", (0, 0, 0)), 3)
        if kind != "point":
            dvec = np.array(_vec(where + " direction", light.get("direction", (0, -1, 0)), 3))
            if np.linalg.norm(dvec) == 0:
                raise ValueError("load_dict(): %s direction must not be zero" % where)
            node["rotation"] = _quaternion_to(dvec / np.linalg.norm(dvec))
        if kind == "spot":
            inner = _number(where + " inner_cone_degrees", light.get("inner_cone_degrees", 0.0), 0, 90)
            outer = _number(where + " outer_cone_degrees", light.get("outer_cone_degrees", 45.0), 0, 90)
            if inner > outer:
                raise ValueError("load_dict(): %s inner_cone_degrees %g exceeds outer_cone_degrees %g"
                                 % (where, inner, outer))
            gl["spot"] = {"innerConeAngle": math.radians(inner), "outerConeAngle": math.radians(outer)}
        lights.append(gl)
        doc["nodes"].append(node)
    if lights:
        doc["extensions"] = {"KHR_lights_punctual": {"lights": lights}}
        used.add("KHR_lights_punctual")
    cam = d.get("camera")
    if cam is not None:
        from . import Camera
        if isinstance(cam, dict):
            cam = dict(cam)
            cam = Camera.from_matrix(cam.pop("matrix"), **cam) if "matrix" in cam else Camera(**cam)
        if not isinstance(cam, Camera):
            raise TypeError("load_dict(): camera must be a vslcuts.Camera or a dict of its arguments")
        cols, yfov, aspect = cam._native()
        persp = {"yfov": yfov, "znear": 1e-3}
        if aspect > 0:
            persp["aspectRatio"] = aspect
        doc["cameras"] = [{"type": "perspective", "perspective": persp}]
        doc["nodes"].append({"name": "camera", "camera": 0, "matrix": cols})
    if not doc["nodes"]:
        raise ValueError("load_dict(): the scene has no meshes and no lights")
    doc["scenes"] = [{"name": str(d.get("name", "load_dict")), "nodes": list(range(len(doc["nodes"])))}]
    if buf.data:
        uri = buffer_uri or "data:application/octet-stream;base64," + base64.b64encode(bytes(buf.data)).decode()
        doc["buffers"] = [{"byteLength": len(buf.data), "uri": uri}]
        doc["bufferViews"], doc["accessors"] = buf.views, buf.accessors
    if not doc["materials"]:
        del doc["materials"]
    if not doc["meshes"]:
        del doc["meshes"]
    if used:
        doc["extensionsUsed"] = sorted(used)
    return doc, bytes(buf.data)


_DIR = None


def write_gltf(d, path=None):
    """Writes the scene dict as a .gltf file with its buffer in a .bin beside it, and returns its
    path: `path`, or a file in a folder of this process's that lives as long as the process (a
    Scene keeps its source for study()). A binary buffer, not base64 in the JSON: on 1.26
    million triangles base64 made load_dict take 14.7 s, the .bin 3.0-3.4 s
    (docs/blender.md)."""
    global _DIR
    if path is None:
        if _DIR is None:
            _DIR = tempfile.TemporaryDirectory(prefix="vslcuts-dict-")
        fd, path = tempfile.mkstemp(suffix=".gltf", dir=_DIR.name)
        os.close(fd)
    path = os.fspath(path)
    stem = os.path.splitext(os.path.basename(path))[0]
    doc, data = to_gltf(d, stem + ".bin")
    if data:
        with open(os.path.join(os.path.dirname(path) or ".", stem + ".bin"), "wb") as f:
            f.write(data)
    with open(path, "w") as f:
        json.dump(doc, f)
    return path

