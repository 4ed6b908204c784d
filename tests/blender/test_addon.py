"""The Blender add-on (blender/vslcuts_blender), headless in Debian's Blender:

    blender -b --factory-startup --python tests/blender/test_addon.py -- VSLCUTS_CLI

(run by ctest as Blender.Addon, with PYTHONPATH on the build's build/python). It builds a room
in bpy (a floor and walls and a cube of Principled BSDF, a point, a sun and an area light, a
camera, no world), then checks:
1. F12 through the engine (a fixed number of iterations) writes the image that vslcuts.render
   gives for the engine's own conversion of the scene, bit for bit;
2. the conversion agrees with Blender's glTF exporter: without the area light (glTF has none),
   `vslcuts render` of the exported file (unitless lighting, convert_lighting_mode='COMPAT') has
   the engine's mean within 3% (both at 64 spp: the noise of the two means is about 1%);
3. the area light is a quad emitting P / (4 A) (Cycles' radiance, bench/bench_blender_units.py):
   the mean rises by what the light alone gives;
4. a Diffuse BSDF is a Lambertian; a linked input is named in the report, not dropped silently;
5. the AOV passes (Depth, Normal, Albedo) reach the render result;
6. Esc (engine.stop_requested, which asks test_break, made to answer True after 1 s) stops a
   60 s render within seconds and keeps the partial image;
7. on the same room with Diffuse BSDFs and no emitter in view, the mean is within 3% of Cycles'
   (unbiased settings; bench/bench_blender_units.py measured these lights within 0.3%);
8. the scene saved as a .blend renders from the command line (`blender -b FILE -E VSLCUTS -f 1`)
   to the EXR that `vslcuts render` gives for the same scene, bit for bit.
Exits non-zero if any check failed."""
import math
import os
import subprocess
import sys
import tempfile
import time

import bpy
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "blender"))
CLI = sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else os.path.join(ROOT, "build", "cli", "vslcuts")

import vslcuts  # noqa: E402
import vslcuts_blender  # noqa: E402
from vslcuts_blender import convert  # noqa: E402

vslcuts_blender.register()
SIZE = 32
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what, flush=True)
    if not ok:
        failures.append(what)


def material(name, kind, color, **inputs):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nodes = m.node_tree.nodes
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    node = nodes.new(kind)
    node.inputs["Color" if kind == "ShaderNodeBsdfDiffuse" else "Base Color"].default_value = color + (1.0,)
    for k, v in inputs.items():
        node.inputs[k].default_value = v
    m.node_tree.links.new(node.outputs[0], out.inputs["Surface"])
    return m, node


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.world = None
    walls, _ = material("walls", "ShaderNodeBsdfPrincipled", (0.6, 0.6, 0.6), Roughness=0.9)
    red, red_node = material("cube", "ShaderNodeBsdfPrincipled", (0.7, 0.2, 0.1), Roughness=0.4)
    # A room: floor and three walls, normals inwards (the planes' +Z, rotated).
    for loc, rot in (((0, 0, 0), (0, 0, 0)), ((0, 2, 2), (math.pi / 2, 0, 0)),
                     ((-2, 0, 2), (0, math.pi / 2, 0)), ((2, 0, 2), (0, -math.pi / 2, 0))):
        bpy.ops.mesh.primitive_plane_add(size=4, location=loc, rotation=rot)
        bpy.context.object.data.materials.append(walls)
    bpy.ops.mesh.primitive_cube_add(size=1, location=(0.3, 0.5, 0.5))
    bpy.context.object.data.materials.append(red)
    bpy.ops.object.light_add(type="POINT", location=(-0.8, 0.0, 3.0))
    bpy.context.object.data.energy = 200.0
    bpy.context.object.data.shadow_soft_size = 0.0
    bpy.ops.object.light_add(type="SUN", rotation=(0.5, 0.3, 0.0))
    bpy.context.object.data.energy = 1.5
    bpy.ops.object.light_add(type="AREA", location=(0.8, 0.5, 3.5))
    area = bpy.context.object
    area.data.energy = 150.0
    area.data.size = 0.6
    bpy.ops.object.camera_add(location=(0.0, -5.5, 2.0), rotation=(math.radians(80), 0.0, 0.0))
    scene.camera = bpy.context.object
    scene.render.engine = "VSLCUTS"
    scene.render.resolution_x = scene.render.resolution_y = SIZE
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    s = scene.vslcuts
    s.method, s.budget, s.samples, s.iterations, s.lights, s.seed = "vpl-cuts", "SAMPLES", 2, 3, 400, 5
    return scene, area, red_node


def read_multilayer(path):
    """{channel name: (H, W) float32} of an uncompressed scanline OpenEXR (Blender's multilayer
    file with exr_codec NONE), read by hand: vslcuts.read_exr wants a main RGB layer."""
    import struct
    data = open(path, "rb").read()
    at, channels, window = 8, [], None
    while data[at] != 0:
        name_end = data.index(b"\0", at)
        name = data[at:name_end].decode()
        type_end = data.index(b"\0", name_end + 1)
        size = struct.unpack_from("<i", data, type_end + 1)[0]
        value = data[type_end + 5:type_end + 5 + size]
        if name == "channels":
            i = 0
            while value[i] != 0:
                end = value.index(b"\0", i)
                channels.append((value[i:end].decode(), struct.unpack_from("<i", value, end + 1)[0]))
                i = end + 1 + 16
        elif name == "dataWindow":
            window = struct.unpack("<4i", value)
        elif name == "compression":
            assert value[0] == 0, "the file must be uncompressed"
        at = type_end + 5 + size
    at += 1
    w, h = window[2] - window[0] + 1, window[3] - window[1] + 1
    offsets = struct.unpack_from("<%dQ" % h, data, at)
    out = {c: np.zeros((h, w), np.float32) for c, _ in channels}
    for off in offsets:
        y = struct.unpack_from("<i", data, off)[0] - window[1]
        pos = off + 8
        for c, kind in channels:
            n = 4 if kind == 2 else 2
            row = np.frombuffer(data, "<f4" if n == 4 else "<f2", w, pos)
            out[c][y] = row
            pos += n * w
    return out


def engine_image(scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return vslcuts.read_exr(path)


def converted(scene):
    d, notes = convert.convert(bpy.context.evaluated_depsgraph_get(), SIZE, SIZE)
    return vslcuts.load_dict(d, default_light=False), notes


with tempfile.TemporaryDirectory(prefix="vslcuts-blender-") as tmp:
    scene, area, red_node = build()
    # 1. The engine's image is vslcuts.render's of its conversion.
    img = engine_image(scene, os.path.join(tmp, "engine.exr"))
    loaded, notes = converted(scene)
    ref = vslcuts.render(loaded, "vpl-cuts", width=SIZE, height=SIZE, spp=2, iterations=3, lights=400, seed=5, quiet=True)
    check(img.shape == (SIZE, SIZE, 3) and img.mean() > 0, "the engine rendered a lit %dx%d image" % (SIZE, SIZE))
    check(np.array_equal(img, ref.rgb), "the engine's image is vslcuts.render's of its conversion, bit for bit")
    check(notes == ["area lights are quads the camera sees (Cycles hides them from the camera)"],
          "a scene of Principled BSDFs converts with only the area light's note (%s)" % notes)

    # 2. Against Blender's glTF exporter, without the area light.
    area.hide_render = True
    scene.vslcuts.method, scene.vslcuts.samples, scene.vslcuts.iterations = "pt", 256, 1
    mine = engine_image(scene, os.path.join(tmp, "no_area.exr"))
    gltf = os.path.join(tmp, "exported.gltf")
    bpy.ops.export_scene.gltf(filepath=gltf, export_format="GLTF_SEPARATE", use_visible=True, export_cameras=True,
                              export_lights=True, export_apply=True, convert_lighting_mode="COMPAT")
    out = os.path.join(tmp, "exported.exr")
    subprocess.run([CLI, "render", gltf, "--method", "pt", "--width", str(SIZE), "--height", str(SIZE), "--spp", "256",
                    "--seed", "9", "--no-default-light", "-q", "--no-png", "-o", out], check=True)
    theirs = vslcuts.read_exr(out)
    ratio = float(mine.mean() / theirs.mean())
    check(abs(ratio - 1) < 0.03, "the mean agrees with Blender's glTF exporter's file within 3%% (ratio %.4f)" % ratio)

    # 3. The area light: the mean it adds is that of the light alone (linearity), and positive.
    area.hide_render = False
    with_area = engine_image(scene, os.path.join(tmp, "with_area.exr"))
    for obj in scene.objects:
        if obj.type == "LIGHT" and obj is not area:
            obj.hide_render = True
    only_area = engine_image(scene, os.path.join(tmp, "only_area.exr"))
    added = float(with_area.mean() - mine.mean())
    check(only_area.mean() > 0 and abs(added / only_area.mean() - 1) < 0.1,
          "the area light adds its own light (%.4g of %.4g)" % (added, only_area.mean()))
    d, _ = convert.convert(bpy.context.evaluated_depsgraph_get(), SIZE, SIZE)
    quad = next(m for m in d["meshes"] if d["materials"][m["material"]].get("emission"))
    p = quad["positions"].astype(np.float64)
    n = np.cross(p[1] - p[0], p[2] - p[0])
    radiance = d["materials"][quad["material"]]["emission"][0]
    check(abs(np.linalg.norm(n) - 0.36) < 1e-5 and n[2] < 0 and abs(radiance - 150 / (4 * 0.36)) < 1e-3,
          "the area light is a 0.6 m quad facing down with radiance P / (4 A), Cycles' own")

    # 4. A Diffuse BSDF is a Lambertian of its colour; a linked input is reported.
    diffuse, _ = material("diffuse", "ShaderNodeBsdfDiffuse", (0.3, 0.5, 0.7))
    dd = convert.material_dict(diffuse, set())
    check(np.allclose(dd["base_color"], (0.3, 0.5, 0.7)) and dd["ior"] == 1.0 and dd["metallic"] == 0.0,
          "a Diffuse BSDF converts to a Lambertian of its colour (%s)" % dd)
    tex = red_node.id_data.nodes.new("ShaderNodeTexChecker")
    red_node.id_data.links.new(tex.outputs["Color"], red_node.inputs["Base Color"])
    _, notes = converted(scene)
    check(any("Base Color" in n and "linked" in n for n in notes), "a linked Base Color is named (%s)" % notes)

    # 5. The AOV passes.
    layer = scene.view_layers[0]
    layer.use_pass_z = layer.use_pass_normal = True
    scene.vslcuts.albedo_pass = True
    scene.vslcuts.method, scene.vslcuts.samples, scene.vslcuts.iterations = "vpl-cuts", 1, 1
    scene.render.image_settings.use_preview = False
    bpy.ops.render.render()
    result = bpy.data.images["Render Result"]
    path = os.path.join(tmp, "passes.exr")
    fmt = scene.render.image_settings
    fmt.file_format, fmt.exr_codec = "OPEN_EXR_MULTILAYER", "NONE"
    result.save_render(path)
    fmt.file_format = "OPEN_EXR"
    layers = read_multilayer(path)
    names = sorted(layers)
    check(all(any(p in n for n in names) for p in ("Depth.Z", "Normal.X", "Albedo.R")),
          "the Depth, Normal and Albedo passes are in the render result (%s)" % names)
    depth = next(v for k, v in layers.items() if "Depth.Z" in k)
    check(float(depth.max()) > 1.0 and np.isfinite(depth).all(),
          "the depth pass holds distances (max %.3g m)" % float(depth.max()))
    layer.use_pass_z = layer.use_pass_normal = False
    scene.vslcuts.albedo_pass = False

    # 6. Esc: test_break answers True after 1 s of a 60 s progressive render.
    engine_module = vslcuts_blender.engine
    original_stop = engine_module.stop_requested
    t0 = time.monotonic()
    engine_module.stop_requested = lambda engine: time.monotonic() - t0 > 1.0
    scene.vslcuts.budget, scene.vslcuts.time = "TIME", 60.0
    stopped = engine_image(scene, os.path.join(tmp, "stopped.exr"))
    took = time.monotonic() - t0
    engine_module.stop_requested = original_stop
    scene.vslcuts.budget = "SAMPLES"
    check(took < 20 and stopped.mean() > 0, "Esc stopped a 60 s render after %.1f s with a partial image" % took)

    # 7. The mean against Cycles, Diffuse BSDFs only, no emitter in view.
    diffuse_walls, _ = material("diffuse walls", "ShaderNodeBsdfDiffuse", (0.6, 0.6, 0.6))
    diffuse_cube, _ = material("diffuse cube", "ShaderNodeBsdfDiffuse", (0.7, 0.2, 0.1))
    for obj in scene.objects:
        if obj.type == "MESH":
            obj.data.materials[0] = diffuse_cube if obj.name.startswith("Cube") else diffuse_walls
        obj.hide_render = False
    scene.camera.location.z, scene.camera.rotation_euler[0] = 1.0, math.radians(60)
    scene.vslcuts.method, scene.vslcuts.samples = "pt", 128
    ours = engine_image(scene, os.path.join(tmp, "ours_diffuse.exr"))
    c = scene.cycles
    c.samples, c.use_adaptive_sampling, c.use_denoising, c.seed = 128, False, False, 1
    c.sample_clamp_direct = c.sample_clamp_indirect = c.blur_glossy = c.light_sampling_threshold = 0.0
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = 64
    scene.render.filter_size = 0.01
    for obj in scene.objects:
        if obj.type == "LIGHT" and obj.data.type != "AREA":
            obj.data.shadow_soft_size = 0.0
    scene.render.engine = "CYCLES"
    cyc = engine_image(scene, os.path.join(tmp, "cycles.exr"))
    scene.render.engine = "VSLCUTS"
    ratio = float(ours.mean() / cyc.mean())
    check(abs(ratio - 1) < 0.03, "the mean is within 3%% of Cycles' on the Diffuse room (ratio %.4f)" % ratio)

    # 8. From the command line: the saved .blend with -E VSLCUTS, against `vslcuts render` of the
    #    same scene (the conversion written as glTF).
    scene.vslcuts.method, scene.vslcuts.samples, scene.vslcuts.iterations = "vpl-cuts", 2, 2
    blend = os.path.join(tmp, "room.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    enable = "import sys; sys.path.insert(0, %r); import vslcuts_blender; vslcuts_blender.register()" % os.path.join(
        ROOT, "blender")
    subprocess.run([bpy.app.binary_path, "-b", blend, "--factory-startup", "--python-expr", enable, "-E", "VSLCUTS",
                    "-o", os.path.join(tmp, "cli_"), "-F", "OPEN_EXR", "-f", "1"], check=True, capture_output=True)
    from_blender = vslcuts.read_exr(os.path.join(tmp, "cli_0001.exr"))
    d, _ = convert.convert(bpy.context.evaluated_depsgraph_get(), SIZE, SIZE)
    gltf = vslcuts.scene_dict.write_gltf(d, os.path.join(tmp, "room.gltf"))
    out = os.path.join(tmp, "room.exr")
    subprocess.run([CLI, "render", gltf, "--method", "vpl-cuts", "--spp", "2", "--iterations", "2", "--lights", "400",
                    "--seed", "5", "--width", str(SIZE), "--height", str(SIZE), "--no-default-light", "-q", "--no-png",
                    "-o", out], check=True)
    check(np.array_equal(from_blender, vslcuts.read_exr(out)),
          "`blender -b room.blend -E VSLCUTS -f 1` writes the CLI's image of the scene, bit for bit")

vslcuts_blender.unregister()
print("Blender add-on: %d failure(s)" % len(failures))
sys.exit(1 if failures else 0)
