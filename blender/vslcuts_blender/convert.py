"""The evaluated Blender scene as a vslcuts.load_dict dict: meshes in world space, materials from
their node trees, point, spot and sun lights, area lights as emitting quads, the camera and the
world colour. What does not map is returned as notes (one line per kind), not silently dropped.

Units (Blender's watts as Cycles reads them, and glTF's as vslcuts reads them, W/sr and W/m^2):
- point and spot lights of power P W: intensity P / (4 pi) W/sr, as Blender's glTF exporter's
  unitless mode (convert_lighting_mode='COMPAT') writes it; a spot's cone is spot_size / 2, its
  inner cone (1 - spot_blend) of that;
- sun of strength S: irradiance S W/m^2;
- area light of power P and area A: a one-sided Lambertian quad of radiance P / (4 A), as Cycles
  emits it (measured by bench/bench_blender_units.py: a quad of P / (pi A) came out 4 / pi =
  1.27x Cycles' light; docs/benchmarks/blender_units.md). Cycles hides area lights from the
  camera, vslcuts's quad is seen: the note says so;
- emission: colour x strength as radiance, W/(m^2 sr).
Blender and glTF share the camera's and the lights' axes (they look down their -Z, +Y up), so
Blender's world coordinates (Z up) are used as they are."""
import math

import numpy as np

_PRINCIPLED = "BSDF_PRINCIPLED"


def _input(node, name, default):
    """An unlinked input's value; a linked one is noted and its default used."""
    sock = node.inputs.get(name)
    if sock is None:
        return default, None
    note = None
    if sock.is_linked:
        note = "%s input '%s' is linked (textures and node networks are not converted): its value is used" % (
            node.bl_idname, name)
    v = sock.default_value
    try:
        return tuple(v)[:3], note
    except TypeError:
        return float(v), note


def _surface(material):
    """The node feeding the material output's Surface, or None."""
    if material is None or not material.use_nodes or material.node_tree is None:
        return None
    out = next((n for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial" and n.is_active_output),
               None) or next((n for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"), None)
    if out is None or not out.inputs["Surface"].is_linked:
        return None
    return out.inputs["Surface"].links[0].from_node


def material_dict(material, notes):
    if material is None:
        return {"base_color": (0.8, 0.8, 0.8), "ior": 1.0}
    node = _surface(material)
    if node is None:
        c = tuple(material.diffuse_color)[:3]
        return {"base_color": c, "roughness": float(material.roughness), "metallic": float(material.metallic)}
    kind = node.type
    d = {"double_sided": not material.use_backface_culling}
    if kind == _PRINCIPLED:
        for key, name, default in (("base_color", "Base Color", (0.8, 0.8, 0.8)), ("metallic", "Metallic", 0.0),
                                   ("roughness", "Roughness", 0.5), ("ior", "IOR", 1.45),
                                   ("transmission", "Transmission", 0.0)):
            v, note = _input(node, name, default)
            if note:
                notes.add(note)
            d[key] = v
        d["ior"] = min(max(d["ior"], 1.0), 10.0)
        e, note = _input(node, "Emission", (0.0, 0.0, 0.0))
        strength, note2 = _input(node, "Emission Strength", 1.0)
        for n in (note, note2):
            if n:
                notes.add(n)
        if max(e) * strength > 0:
            d["emission"] = tuple(c * strength for c in e)
    elif kind == "BSDF_DIFFUSE":
        c, note = _input(node, "Color", (0.8, 0.8, 0.8))
        if note:
            notes.add(note)
        d.update(base_color=c, ior=1.0, roughness=1.0, metallic=0.0)
    elif kind == "EMISSION":
        c, note = _input(node, "Color", (1.0, 1.0, 1.0))
        strength, note2 = _input(node, "Strength", 1.0)
        for n in (note, note2):
            if n:
                notes.add(n)
        d.update(base_color=(0.0, 0.0, 0.0), ior=1.0, emission=tuple(x * strength for x in c))
    else:
        notes.add("shader %s is not converted (Principled, Diffuse and Emission are): a grey Lambertian instead"
                  % node.bl_idname)
        d.update(base_color=(0.8, 0.8, 0.8), ior=1.0)
    return d


def _direction(matrix):
    """Where a Blender light (or camera) looks: its -Z in world space, normalised."""
    m = np.array(matrix, dtype=np.float64)
    d = -m[:3, 2]
    return tuple(d / np.linalg.norm(d))


def convert(depsgraph, width, height):
    """(scene dict, notes) for vslcuts.load_dict; width x height is the render's size."""
    notes = set()
    meshes, materials, lights = [], {}, []
    names = {}

    def material_name(mat):
        key = mat.name if mat is not None else None
        if key not in names:
            names[key] = "m%d" % len(names)
            materials[names[key]] = material_dict(mat, notes)
        return names[key]

    for inst in depsgraph.object_instances:
        obj = inst.object
        m = np.array(inst.matrix_world, dtype=np.float64)
        if obj.type == "MESH":
            mesh = obj.to_mesh()
            try:
                mesh.calc_loop_triangles()
                if not len(mesh.loop_triangles):
                    continue
                mesh.calc_normals_split()
                co = np.empty(len(mesh.vertices) * 3, np.float64)
                mesh.vertices.foreach_get("co", co)
                co = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
                tri_v = np.empty(len(mesh.loop_triangles) * 3, np.int64)
                mesh.loop_triangles.foreach_get("vertices", tri_v)
                tri_l = np.empty(len(mesh.loop_triangles) * 3, np.int64)
                mesh.loop_triangles.foreach_get("loops", tri_l)
                mat_i = np.empty(len(mesh.loop_triangles), np.int64)
                mesh.loop_triangles.foreach_get("material_index", mat_i)
                ln = np.empty(len(mesh.loops) * 3, np.float64)
                mesh.loops.foreach_get("normal", ln)
                normal_matrix = np.linalg.inv(m[:3, :3]).T
                ln = ln.reshape(-1, 3) @ normal_matrix.T
                ln /= np.maximum(np.linalg.norm(ln, axis=1, keepdims=True), 1e-30)
                for k in np.unique(mat_i):
                    sel = np.nonzero(mat_i == k)[0]
                    corners = (sel[:, None] * 3 + np.arange(3)).reshape(-1)
                    mat = obj.material_slots[int(k)].material if int(k) < len(obj.material_slots) else None
                    meshes.append({"positions": co[tri_v[corners]].astype(np.float32),
                                   "normals": ln[tri_l[corners]].astype(np.float32),
                                   "indices": np.arange(len(corners), dtype=np.uint32).reshape(-1, 3),
                                   "material": material_name(mat)})
            finally:
                obj.to_mesh_clear()
        elif obj.type == "LIGHT":
            light = obj.data
            color = tuple(light.color)
            pos = tuple(m[:3, 3])
            if light.type == "POINT":
                lights.append({"type": "point", "position": pos, "color": color, "intensity": light.energy / (4 * math.pi)})
            elif light.type == "SPOT":
                outer = math.degrees(light.spot_size / 2)
                lights.append({"type": "spot", "position": pos, "direction": _direction(m), "color": color,
                               "intensity": light.energy / (4 * math.pi), "outer_cone_degrees": min(outer, 90.0),
                               "inner_cone_degrees": min(outer * (1 - light.spot_blend), 90.0)})
            elif light.type == "SUN":
                lights.append({"type": "directional", "direction": _direction(m), "color": color,
                               "intensity": light.energy})
            elif light.type == "AREA":
                sx = light.size
                sy = light.size_y if light.shape in ("RECTANGLE", "ELLIPSE") else light.size
                if light.shape in ("DISK", "ELLIPSE"):
                    notes.add("a %s area light is converted to the rectangle of its area" % light.shape.lower())
                    sx, sy = sx * math.sqrt(math.pi) / 2, sy * math.sqrt(math.pi) / 2
                corners = np.array([[-sx / 2, -sy / 2, 0], [sx / 2, -sy / 2, 0], [sx / 2, sy / 2, 0], [-sx / 2, sy / 2, 0]])
                world = corners @ m[:3, :3].T + m[:3, 3]
                area = np.linalg.norm(np.cross(world[1] - world[0], world[3] - world[0]))
                if not area > 1e-12:
                    notes.add("an area light of size 0 is left out (it would be a point of infinite radiance)")
                    continue
                radiance = light.energy / (4 * area)
                notes.add("area lights are quads the camera sees (Cycles hides them from the camera)")
                # Faces its -Z: the quad's winding makes its normal -Z of the light.
                key = "area%d" % len(lights)
                materials[key] = {"base_color": (0.0, 0.0, 0.0), "ior": 1.0,
                                  "emission": tuple(c * radiance for c in color)}
                meshes.append({"positions": world[[0, 3, 2, 1]].astype(np.float32),
                               "indices": np.array([[0, 1, 2], [0, 2, 3]], np.uint32), "material": key})
            if getattr(light, "shadow_soft_size", 0) > 0 and light.type in ("POINT", "SPOT"):
                notes.add("a point or spot light's radius (shadow_soft_size) is ignored: vslcuts's are points")
        elif obj.type not in ("CAMERA", "EMPTY"):
            notes.add("objects of type %s are not converted" % obj.type)
    d = {"meshes": meshes, "materials": materials, "lights": lights, "name": depsgraph.scene.name}
    cam_obj = depsgraph.scene.camera
    if cam_obj is not None:
        cam = cam_obj.evaluated_get(depsgraph)
        m = np.array(cam.matrix_world, dtype=np.float64)
        m[:3, :3] /= np.linalg.norm(m[:3, :3], axis=0)  # no scale
        data = cam.data
        if data.type != "PERSP":
            notes.add("a %s camera is rendered as a perspective one" % data.type.lower())
        # Blender's field of view: the sensor's width spans the larger image side (AUTO) or the
        # width (HORIZONTAL); the sensor's height spans the height (VERTICAL).
        fit, aspect = data.sensor_fit, width / height
        if fit == "VERTICAL":
            yfov = 2 * math.atan(data.sensor_height / (2 * data.lens))
        else:
            half = data.sensor_width / (2 * data.lens)
            yfov = 2 * math.atan(half if fit == "AUTO" and height > width else half / aspect)
        d["camera"] = {"matrix": m, "yfov_degrees": math.degrees(yfov), "aspect_ratio": aspect}
    world = depsgraph.scene.world
    if world is not None:
        color = tuple(world.color)
        if world.use_nodes and world.node_tree is not None:
            bg = next((n for n in world.node_tree.nodes if n.type == "BACKGROUND"), None)
            if bg is not None:
                c, note = _input(bg, "Color", (0.05, 0.05, 0.05))
                s, note2 = _input(bg, "Strength", 1.0)
                for n in (note, note2):
                    if n:
                        notes.add(n.replace("is linked", "is linked (an HDRI is not converted)"))
                color = tuple(x * s for x in c)
        if max(color) > 0:
            d["environment"] = color
    return d, sorted(notes)
