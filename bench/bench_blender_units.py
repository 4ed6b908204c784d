"""The Blender add-on's units against Cycles: a Diffuse BSDF room lit by each of a point, a spot,
a sun, an area light and an emitting plane alone, rendered by Cycles (unbiased settings,
docs/benchmarks/cycles.md) and by the vslcuts engine's path tracer; prints each light's mean
ratio (vslcuts / Cycles). Runs inside Debian's Blender:

    PYTHONPATH=build/python blender -b --factory-startup --python bench/bench_blender_units.py -- [SIZE] [SPP]

Not run in CI (minutes of Cycles)."""
import math
import os
import sys
import tempfile

import bpy
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "blender"))
import vslcuts  # noqa: E402
import vslcuts_blender  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
SIZE = int(args[0]) if args else 64
SPP = int(args[1]) if len(args) > 1 else 1024
vslcuts_blender.register()


def diffuse(name, color, emission=None):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nodes = m.node_tree.nodes
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    if emission is None:
        node = nodes.new("ShaderNodeBsdfDiffuse")
        node.inputs["Color"].default_value = color + (1.0,)
    else:
        node = nodes.new("ShaderNodeEmission")
        node.inputs["Color"].default_value = color + (1.0,)
        node.inputs["Strength"].default_value = emission
    m.node_tree.links.new(node.outputs[0], out.inputs["Surface"])
    return m


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.world = None
    walls = diffuse("walls", (0.6, 0.6, 0.6))
    for loc, rot in (((0, 0, 0), (0, 0, 0)), ((0, 2, 2), (math.pi / 2, 0, 0)), ((-2, 0, 2), (0, math.pi / 2, 0)),
                     ((2, 0, 2), (0, -math.pi / 2, 0)), ((0, 0, 4), (math.pi, 0, 0))):
        bpy.ops.mesh.primitive_plane_add(size=4, location=loc, rotation=rot)
        bpy.context.object.data.materials.append(walls)
    bpy.ops.mesh.primitive_cube_add(size=1, location=(0.3, 0.5, 0.5))
    bpy.context.object.data.materials.append(diffuse("cube", (0.7, 0.3, 0.2)))
    lights = {}
    bpy.ops.object.light_add(type="POINT", location=(-0.8, 0.0, 3.0))
    lights["point 100 W"] = bpy.context.object
    bpy.context.object.data.energy = 100.0
    bpy.ops.object.light_add(type="SPOT", location=(0.8, -0.5, 3.5))
    lights["spot 300 W, 60 deg, blend 0"] = bpy.context.object
    bpy.context.object.data.energy = 300.0
    bpy.context.object.data.spot_size = math.radians(60)
    bpy.context.object.data.spot_blend = 0.0
    bpy.ops.object.light_add(type="SUN", rotation=(0.3, 0.2, 0.0))
    lights["sun 2 W/m^2 (through an opening)"] = bpy.context.object
    bpy.context.object.data.energy = 2.0
    bpy.ops.object.light_add(type="AREA", location=(0.0, 0.5, 3.9))
    lights["area 100 W, 0.5 m square"] = bpy.context.object
    bpy.context.object.data.energy = 100.0
    bpy.context.object.data.size = 0.5
    bpy.ops.mesh.primitive_plane_add(size=0.5, location=(-1.0, 1.0, 3.95), rotation=(math.pi, 0, 0))
    lights["emitting plane, strength 5"] = bpy.context.object
    bpy.context.object.data.materials.append(diffuse("lamp", (1.0, 1.0, 1.0), emission=5.0))
    for l in lights.values():
        if l.type == "LIGHT" and l.data.type != "AREA":  # an area light's size is the same property
            l.data.shadow_soft_size = 0.0
    # Looking down at the room, with no emitter in view: Cycles hides area lights from the
    # camera, where vslcuts's area-light quad is seen, and the means compare light, not that.
    bpy.ops.object.camera_add(location=(0.0, -1.9, 1.0), rotation=(math.radians(60), 0.0, 0.0))
    scene.camera = bpy.context.object
    scene.camera.data.lens = 14
    # The sun comes in through the open front (the camera's side has no wall).
    r = scene.render
    r.resolution_x = r.resolution_y = SIZE
    r.resolution_percentage = 100
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.filter_size = 0.01  # Cycles' box-like pixel filter
    scene.view_settings.view_transform = "Standard"
    c = scene.cycles
    c.samples, c.use_adaptive_sampling, c.use_denoising = SPP, False, False
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.blur_glossy, c.light_sampling_threshold = 0.0, 0.0
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = 64
    c.volume_bounces = c.transparent_max_bounces = 64
    c.caustics_reflective = c.caustics_refractive = True
    c.seed = 1
    r.threads_mode, r.threads = "FIXED", 2
    s = scene.vslcuts
    s.method, s.budget, s.samples = "pt", "SAMPLES", SPP
    return scene, lights


def render(scene, engine, path):
    scene.render.engine = engine
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return vslcuts.read_exr(path)


scene, lights = build()
rows = []
with tempfile.TemporaryDirectory(prefix="vslcuts-units-") as tmp:
    for name, obj in lights.items():
        for other in lights.values():
            other.hide_render = other is not obj
        cyc = render(scene, "CYCLES", os.path.join(tmp, "cycles.exr"))
        ours = render(scene, "VSLCUTS", os.path.join(tmp, "ours.exr"))
        lum = lambda a: float((0.2126 * a[..., 0] + 0.7152 * a[..., 1] + 0.0722 * a[..., 2]).mean())
        rows.append((name, lum(ours), lum(cyc)))
        print("| %s | %.4g | %.4g | %.3f |" % (name, rows[-1][1], rows[-1][2], rows[-1][1] / rows[-1][2]), flush=True)
print("\n| light (alone) | vslcuts mean | Cycles mean | vslcuts / Cycles |\n|---|---:|---:|---:|")
for name, a, b in rows:
    print("| %s | %.4g | %.4g | %.3f |" % (name, a, b, a / b))
print("(%dx%d, %d spp each, Blender %s)" % (SIZE, SIZE, SPP, bpy.app.version_string))
