#!/usr/bin/env python3
"""This renderer against Blender Cycles on the same glTF files: noise x time at equal render time.

Run with Debian's Python (it has numpy; the script itself needs only the standard library):

    /usr/bin/python3 bench/bench_cycles.py [--size 64] [--time 20] [--ref-time 200] [--seeds 2]
        [--scenes data/a.gltf,...] [--methods pt,vsl-cuts] [--lambert] [--out DIR]
        [--cli build/cli/vslcuts] [--blender blender]

Needs `blender` on PATH (Debian 12: `apt-get install blender`, Cycles 3.4); without it the script
says so and exits 0. It is not run in CI.

For each scene (default: every data/*.gltf), at SIZE x SIZE:
1. Cycles, in the background (`blender -b --factory-startup --python SCRIPT -- ...`): the factory
   scene emptied, the glTF imported (`convert_lighting_mode='COMPAT'`: glTF intensities as W/sr,
   lux as W/m^2), lights made points (radius 0), the glTF camera, no world, CPU, 2 threads, no
   adaptive sampling, no denoising, no clamping, no glossy blur, no light threshold, 64 bounces of
   every kind, a 1-pixel box filter, `cycles.time_limit` = the time budget with 2^20 samples,
   a plain RGB float EXR. The time is measured inside Blender around the render itself
   (render_pre .. render_post: Cycles' scene sync and BVH build count, Blender's start-up and the
   import do not).
   A reference of --ref-time seconds (seed 1000), then --seeds runs (seeds 1..N) of --time.
2. This renderer (`vslcuts render ... --threads 2`): a path-traced (`pt`) reference of --ref-time
   seconds (seed 1000), then --seeds runs of each --methods entry of --time seconds (the many-light
   methods render progressive iterations). Time = the stats' prepare + render (the scene load and
   BVH build are not counted; they are milliseconds here).
3. Noise: relMSE from two seeds, relMSE(A vs B) / 2 (no reference needed, so the reference's own
   noise does not enter), and relMSE of each run against its own renderer's reference (which
   also holds the method's bias, and the reference's noise of about 1/10 of the run's).
   noise x time = relMSE x time (lower is faster); speed vs Cycles = Cycles' noise x time / ours.
   With one seed the reference figure is the noise figure.
4. The mean luminance ratio of our reference to Cycles' reference (`vslcuts compare --json`).

Known traps (why each renderer is compared with its own reference, and images with each other
only on the --lambert copies):
- Cycles 3.4's glTF importer maps metallic-roughness to the Principled BSDF v1: a Burley diffuse
  that the specular layer does not darken (Specular 0.5 whatever the glTF ior, so even the ior-1
  "Lambert" surfaces of data/ get a specular lobe); 14-24% more albedo at base colour 0.8 than the
  glTF BRDF this renderer uses (Lambert under a Fresnel-weighted layer).
- Cycles' spot light has an extra cosine (its attenuation is cos(angle to the axis)) and a
  smoothstep band over spot_blend x (1 - cos outer), not glTF's linear ramp from the outer to the
  inner cone in cosine.
- Cycles' emission is two-sided (a one-sided glTF emitter, doubleSided false, also lights from
  its back in Cycles).
- Cycles 3.4 has no light tree (3.5 added one): many emitters are picked by power only.
- The glTF Ward extras (extras.vslcuts) are ours alone; Cycles sees their GGX fallback.
- Cycles' max_bounces 64 is our --max-depth 65 (pbrt's meaning); ours runs unlimited with Russian
  roulette from depth 3. Paths past 64 bounces carry nothing measurable here.

--lambert renders Lambert-only copies of the scenes (written into OUT): each material keeps its
base colour factor and texture, normal map, emission and alpha; metallic 0, roughness 1,
KHR_materials_specular specularFactor 0 and KHR_materials_ior 1 (either alone makes this
renderer's glTF BRDF pure Lambert: lib/material/material.cpp, F0 = F90 = 0), no transmission,
volume, anisotropy, clearcoat, sheen or Ward extras, and extras.vslcuts_bench_lambert = 1, by
which the Blender-side script swaps each Principled BSDF for a Diffuse BSDF (roughness 0, the
same base colour input) plus an Emission of the same colour and strength, made one-sided
(Geometry > Backfacing) unless the glTF material is doubleSided. Spots get hard edges
(innerConeAngle = 0.999 outerConeAngle), and in Cycles a light node tree divides the spot's
strength by its extra cosine (Geometry > Normal of a light shader is the direction from the
light; --keep-spot-cosine leaves it). There the two renderers' images should agree: the
printed mean ratio is the check.

Writes OUT/SCENE/*.exr, *.json, the Blender logs, and OUT/summary.json.
"""
import argparse
import glob
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The Blender-side script: run as `blender -b --factory-startup --python-exit-code 1 --python
# THIS -- --gltf F --out X.exr --stats X.json --size S --time T --seed N --threads 2 [--lambert]`.
BLENDER_SCRIPT = r'''
import argparse, json, math, re, sys, time
import bpy
from mathutils import Vector

p = argparse.ArgumentParser()
p.add_argument("--gltf", required=True)
p.add_argument("--out", required=True)
p.add_argument("--stats", required=True)
p.add_argument("--size", type=int, required=True)
p.add_argument("--time", type=float, required=True)
p.add_argument("--samples", type=int, default=1 << 20)
p.add_argument("--seed", type=int, default=0)
p.add_argument("--threads", type=int, default=2)
p.add_argument("--bounces", type=int, default=64)
p.add_argument("--lambert", action="store_true")
p.add_argument("--keep-spot-cosine", action="store_true")
a = p.parse_args(sys.argv[sys.argv.index("--") + 1:])

# The factory start-up scene has a cube, a light and a camera: delete every object (and the
# world) before the import.
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o, do_unlink=True)
for w in list(bpy.data.worlds):
    bpy.data.worlds.remove(w)

# Debian 12's Blender 3.4.1 runs on the system numpy 1.24, which removed the `np.bool` alias that
# the 3.4 glTF importer still uses (gltf2_blender_mesh.py, set_poly_smoothing): put it back for
# this process only, or every import of a mesh fails with AttributeError.
import numpy
if "bool" not in numpy.__dict__:
    numpy.bool = bool

# COMPAT: glTF point/spot intensity (cd read as W/sr) -> Blender W = I * 4 pi, sun lux (as
# W/m^2) -> strength as is. (3.4's importer has this keyword; SPEC would divide by 683.)
t_import = time.perf_counter()
bpy.ops.import_scene.gltf(filepath=a.gltf, convert_lighting_mode="COMPAT")
t_import = time.perf_counter() - t_import
scene = bpy.context.scene

cams = [o for o in scene.objects if o.type == "CAMERA"]
if not cams:
    raise SystemExit("bench_cycles: the glTF has no camera")
scene.camera = cams[0]
scene.world = None  # no world: a black background that is not sampled as a light

lights = []
for o in scene.objects:
    if o.type != "LIGHT":
        continue
    L = o.data
    L.shadow_soft_size = 0.0  # glTF punctual lights are points
    info = {"name": o.name, "type": L.type, "energy": L.energy, "color": list(L.color)}
    if L.type == "SPOT":
        info.update(spot_size=L.spot_size, spot_blend=L.spot_blend)
        if a.lambert and not a.keep_spot_cosine:
            # Cycles 3.4 multiplies a spot's intensity by cos(angle to its axis): divide it out.
            # In a light shader Geometry > Normal is Ng = -D, the direction from the light to
            # the receiver, in world space; the axis is the light's -Z.
            axis = (o.matrix_world.to_3x3() @ Vector((0.0, 0.0, -1.0))).normalized()
            L.use_nodes = True
            nt = L.node_tree
            em = next(n for n in nt.nodes if n.type == "EMISSION")
            geo = nt.nodes.new("ShaderNodeNewGeometry")
            dot = nt.nodes.new("ShaderNodeVectorMath")
            dot.operation = "DOT_PRODUCT"
            nt.links.new(geo.outputs["Normal"], dot.inputs[0])
            dot.inputs[1].default_value = axis
            mx = nt.nodes.new("ShaderNodeMath")
            mx.operation = "MAXIMUM"
            nt.links.new(dot.outputs["Value"], mx.inputs[0])
            mx.inputs[1].default_value = 1e-6
            div = nt.nodes.new("ShaderNodeMath")
            div.operation = "DIVIDE"
            div.inputs[0].default_value = em.inputs["Strength"].default_value
            nt.links.new(mx.outputs["Value"], div.inputs[1])
            nt.links.new(div.outputs["Value"], em.inputs["Strength"])
            info["cosine_divided_out"] = True
    lights.append(info)


def copy_input(nt, src, dst):
    """dst takes src's link, or its value."""
    if src.is_linked:
        nt.links.new(src.links[0].from_socket, dst)
    elif hasattr(src, "default_value") and hasattr(dst, "default_value"):
        v = src.default_value
        try:
            dst.default_value = v
        except (TypeError, ValueError):
            dst.default_value = tuple(v)[:len(dst.default_value)]


def lambertize(mat):
    """Each Principled BSDF of `mat` -> Diffuse BSDF (+ one-sided Emission, + alpha)."""
    nt = mat.node_tree
    one_sided = mat.use_backface_culling  # the importer: backface culling = not doubleSided
    swapped = 0
    for pr in [n for n in nt.nodes if n.type == "BSDF_PRINCIPLED"]:
        diff = nt.nodes.new("ShaderNodeBsdfDiffuse")
        diff.inputs["Roughness"].default_value = 0.0  # 0 = Lambert (Oren-Nayar above)
        copy_input(nt, pr.inputs["Base Color"], diff.inputs["Color"])
        if pr.inputs["Normal"].is_linked:
            copy_input(nt, pr.inputs["Normal"], diff.inputs["Normal"])
        out = diff.outputs["BSDF"]
        ec, es = pr.inputs["Emission"], pr.inputs["Emission Strength"]
        if (ec.is_linked or max(ec.default_value[:3]) > 0) and (es.is_linked or es.default_value != 0):
            em = nt.nodes.new("ShaderNodeEmission")
            copy_input(nt, ec, em.inputs["Color"])
            copy_input(nt, es, em.inputs["Strength"])
            emo = em.outputs["Emission"]
            if one_sided:
                geo = nt.nodes.new("ShaderNodeNewGeometry")
                mix = nt.nodes.new("ShaderNodeMixShader")  # back face: the empty input, black
                nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
                nt.links.new(emo, mix.inputs[1])
                emo = mix.outputs["Shader"]
            add = nt.nodes.new("ShaderNodeAddShader")
            nt.links.new(out, add.inputs[0])
            nt.links.new(emo, add.inputs[1])
            out = add.outputs["Shader"]
        al = pr.inputs["Alpha"]
        if al.is_linked or al.default_value < 1.0:
            tr = nt.nodes.new("ShaderNodeBsdfTransparent")
            mix = nt.nodes.new("ShaderNodeMixShader")
            copy_input(nt, al, mix.inputs["Fac"])
            nt.links.new(tr.outputs["BSDF"], mix.inputs[1])
            nt.links.new(out, mix.inputs[2])
            out = mix.outputs["Shader"]
        for l in list(pr.outputs["BSDF"].links):
            nt.links.new(out, l.to_socket)
        nt.nodes.remove(pr)
        swapped += 1
    return swapped


swapped = 0
for mat in bpy.data.materials:
    if a.lambert and mat.get("vslcuts_bench_lambert") and mat.use_nodes:
        swapped += lambertize(mat)

c = scene.cycles
scene.render.engine = "CYCLES"
c.device = "CPU"
c.samples = a.samples
c.time_limit = a.time  # seconds of path tracing, sync excluded (Cycles >= 3.0)
c.use_adaptive_sampling = False
c.use_denoising = False
c.sample_clamp_indirect = 0.0
c.sample_clamp_direct = 0.0
c.blur_glossy = 0.0
c.light_sampling_threshold = 0.0
c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = a.bounces
c.volume_bounces = c.transparent_max_bounces = a.bounces
c.pixel_filter_type = "BOX"
c.filter_width = 1.0  # one pixel (the default 1.5 would blur over neighbours)
c.seed = a.seed
c.use_animated_seed = False
c.film_exposure = 1.0
r = scene.render
r.threads_mode = "FIXED"
r.threads = a.threads
r.resolution_x = r.resolution_y = a.size
r.resolution_percentage = 100
r.pixel_aspect_x = r.pixel_aspect_y = 1.0
r.use_border = False
r.film_transparent = False
r.use_motion_blur = False
r.use_compositing = False
r.use_sequencer = False
r.use_persistent_data = False
r.dither_intensity = 0.0
r.use_file_extension = False
r.filepath = a.out
im = r.image_settings
im.file_format = "OPEN_EXR"  # plain, not OPEN_EXR_MULTILAYER: channels R, G, B
im.color_mode = "RGB"
im.color_depth = "32"
im.exr_codec = "ZIP"
scene.view_settings.view_transform = "Standard"  # EXR pixels stay scene-linear anyway
scene.view_settings.look = "None"
scene.view_settings.exposure = 0.0
scene.view_settings.gamma = 1.0

stamps = {}
def on_pre(*_):
    stamps["pre"] = time.perf_counter()
def on_post(*_):
    stamps["post"] = time.perf_counter()
bpy.app.handlers.render_pre.append(on_pre)
bpy.app.handlers.render_post.append(on_post)

t0 = time.perf_counter()
print("bench_cycles: render start %.6f" % t0, flush=True)
bpy.ops.render.render(write_still=True)
t1 = time.perf_counter()
print("bench_cycles: render end %.6f (%.3f s)" % (t1, t1 - t0), flush=True)

# (The sample count is read from Blender's progress lines by the caller: render_stats handlers
# are not handed the stats text in 3.4.)
st = {"version": bpy.app.version_string, "render_time": stamps.get("post", t1) - stamps.get("pre", t0),
      "wall_time": t1 - t0, "import_time": t_import, "lights": lights, "lambert_swapped": swapped,
      "settings": {"size": a.size, "time_limit": a.time, "max_samples": a.samples, "seed": a.seed,
                   "threads": a.threads, "bounces": a.bounces, "lambert": a.lambert,
                   "sampling_pattern": c.sampling_pattern}}
with open(a.stats, "w") as f:
    json.dump(st, f, indent=1)
'''


def run(cmd, log=None):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if log:
        with open(log, "w") as f:
            f.write(" ".join(cmd) + "\n" + r.stdout)
    if r.returncode != 0:
        tail = "\n".join(r.stdout.splitlines()[-30:])
        sys.exit("bench_cycles: failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), tail))
    return r.stdout


def compare(cli, test, ref):
    return json.loads(run([cli, "compare", test, ref, "--json"]))


def load_json(path):
    with open(path) as f:
        return json.load(f)


def file_hash(path):
    with open(path, "rb") as f:
        return hashlib.sha1(f.read()).hexdigest()


# --- Lambert copies -------------------------------------------------------------------------

KEEP_MATERIAL_EXT = ("KHR_materials_emissive_strength",)


def lambert_copy(src, dst_dir):
    """Write a Lambert-only copy of glTF `src` into dst_dir (see the module doc); its path."""
    with open(src) as f:
        g = json.load(f)
    for m in g.get("materials", []):
        pbr = m.setdefault("pbrMetallicRoughness", {})
        keep = {k: pbr[k] for k in ("baseColorFactor", "baseColorTexture") if k in pbr}
        keep["metallicFactor"] = 0.0
        keep["roughnessFactor"] = 1.0
        m["pbrMetallicRoughness"] = keep
        m.pop("occlusionTexture", None)
        ext = {k: v for k, v in m.get("extensions", {}).items() if k in KEEP_MATERIAL_EXT}
        ext["KHR_materials_specular"] = {"specularFactor": 0.0}
        ext["KHR_materials_ior"] = {"ior": 1.0}
        m["extensions"] = ext
        extras = m.get("extras") if isinstance(m.get("extras"), dict) else {}
        extras.pop("vslcuts", None)  # the Ward model is ours alone
        extras["vslcuts_bench_lambert"] = 1
        m["extras"] = extras
    used = [e for e in g.get("extensionsUsed", []) if not e.startswith("KHR_materials_")
            or e in KEEP_MATERIAL_EXT]
    g["extensionsUsed"] = sorted(set(used + ["KHR_materials_specular", "KHR_materials_ior"]))
    if "extensionsRequired" in g:
        g["extensionsRequired"] = [e for e in g["extensionsRequired"] if e in g["extensionsUsed"]]
    for L in g.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", []):
        if L.get("type") == "spot":
            s = L.setdefault("spot", {})
            outer = s.get("outerConeAngle", math.pi / 4)
            s["outerConeAngle"] = outer
            s["innerConeAngle"] = outer * 0.999  # a hard edge: no falloff band to disagree on
    # External buffers and images go along, at the same relative paths.
    for item in g.get("buffers", []) + g.get("images", []):
        uri = item.get("uri")
        if uri and not uri.startswith("data:"):
            rel = os.path.normpath(uri)
            if rel.startswith("..") or os.path.isabs(rel):
                sys.exit("bench_cycles: %s: %s lies outside the scene's folder; cannot copy it" % (src, uri))
            os.makedirs(os.path.dirname(os.path.join(dst_dir, rel)) or dst_dir, exist_ok=True)
            shutil.copyfile(os.path.join(os.path.dirname(src), rel), os.path.join(dst_dir, rel))
    dst = os.path.join(dst_dir, os.path.splitext(os.path.basename(src))[0] + "_lambert.gltf")
    with open(dst, "w") as f:
        json.dump(g, f)
    return dst


# --- renders ----------------------------------------------------------------------------------

def cycles_render(a, script, scene, d, tag, seconds, seed, key):
    """One Cycles render; a reference (`key` set) is reused when its settings match."""
    exr, js, log = (os.path.join(d, "cycles_%s.%s" % (tag, e)) for e in ("exr", "json", "log"))
    if key and not a.fresh and os.path.exists(exr) and os.path.exists(js) and load_json(js).get("key") == key:
        print("  cycles %-8s reused (%s)" % (tag, exr), flush=True)
        return exr, load_json(js)
    cmd = [a.blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python", script, "--",
           "--gltf", os.path.abspath(scene), "--out", os.path.abspath(exr), "--stats", os.path.abspath(js),
           "--size", str(a.size), "--time", str(seconds), "--seed", str(seed), "--threads", str(a.threads)]
    if a.lambert:
        cmd.append("--lambert")
    if a.keep_spot_cosine:
        cmd.append("--keep-spot-cosine")
    out = run(cmd, log)
    if not os.path.exists(exr) or not os.path.exists(js):
        sys.exit("bench_cycles: Blender wrote no %s (see %s)" % (exr, log))
    st = load_json(js)
    st["key"] = key
    # Progress lines "... | Sample N/M": the largest N seen (Cycles counts in batches; the last
    # batch's start is printed, so this is the samples taken to within a batch).
    done = [int(n) for n in re.findall(r"\| Sample (\d+)/\d+", out)]
    st["samples"] = max(done) if done else None
    with open(js, "w") as f:
        json.dump(st, f, indent=1)
    print("  cycles %-8s %6.2f s, %s samples" % (tag, st["render_time"], st["samples"]), flush=True)
    return exr, st


def ours_render(a, scene, d, method, tag, seconds, seed, key):
    exr, js = os.path.join(d, "ours_%s.exr" % tag), os.path.join(d, "ours_%s.json" % tag)
    if key and not a.fresh and os.path.exists(exr) and os.path.exists(js) and load_json(js).get("bench_key") == key:
        print("  ours   %-8s reused (%s)" % (tag, exr), flush=True)
        return exr, load_json(js)
    run([a.cli, "render", scene, "--method", method, "--width", str(a.size), "--height", str(a.size),
         "--time", str(seconds), "--seed", str(seed), "--threads", str(a.threads), "-o", exr,
         "--stats", js, "--no-png", "-q"])
    st = load_json(js)
    st["bench_key"] = key
    with open(js, "w") as f:
        json.dump(st, f, indent=1)
    print("  ours   %-8s %6.2f s, %s spp" % (tag, st["time"]["prepare"] + st["time"]["render"], st.get("spp")),
          flush=True)
    return exr, st


def noise_figures(a, runs, ref):
    """runs: [(exr, time)]. relMSE from the seed pair and against the reference, mean ratio."""
    vs_ref = [compare(a.cli, exr, ref) for exr, _ in runs]
    t = sum(t for _, t in runs) / len(runs)
    r = {"time": t, "times": [t for _, t in runs],
         "relmse_vs_ref": sum(m["relmse"] for m in vs_ref) / len(vs_ref),
         "mean_ratio_vs_ref": sum(m["mean_luminance_ratio"] for m in vs_ref) / len(vs_ref),
         "relmse_pair": None}
    if len(runs) >= 2:
        # Two independent estimates of equal variance: E relMSE(A vs B) = 2 relMSE of one.
        pairs = [compare(a.cli, runs[k][0], runs[k + 1][0])["relmse"] / 2 for k in range(0, len(runs) - 1, 2)]
        r["relmse_pair"] = sum(pairs) / len(pairs)
    r["relmse"] = r["relmse_pair"] if r["relmse_pair"] is not None and a.noise == "pair" else r["relmse_vs_ref"]
    r["noise_x_time"] = r["relmse"] * t
    return r


def bench_scene(a, script, scene_src):
    name = os.path.splitext(os.path.basename(scene_src))[0] + ("_lambert" if a.lambert else "")
    d = os.path.join(a.out, name)
    os.makedirs(d, exist_ok=True)
    scene = lambert_copy(scene_src, d) if a.lambert else scene_src
    h = file_hash(scene)
    print("%s (%dx%d, %g s a run, references %g s%s)" % (scene_src, a.size, a.size, a.time, a.ref_time,
          ", Lambert copy" if a.lambert else ""), flush=True)
    key = {"scene": h, "size": a.size, "time": a.ref_time, "threads": a.threads, "lambert": a.lambert,
           "keep_spot_cosine": a.keep_spot_cosine}
    c_ref, c_ref_st = cycles_render(a, script, scene, d, "ref", a.ref_time, 1000, key)
    c_runs = [cycles_render(a, script, scene, d, "s%d" % s, a.time, s, None) for s in range(1, a.seeds + 1)]
    o_ref, _ = ours_render(a, scene, d, "pt", "ref_pt", a.ref_time, 1000, key)
    result = {"scene": scene_src, "rendered": scene, "lambert": a.lambert, "size": a.size, "time": a.time,
              "ref_time": a.ref_time, "seeds": a.seeds, "cycles_ref_samples": c_ref_st.get("samples"),
              "ref_mean_ratio_ours_over_cycles": compare(a.cli, o_ref, c_ref)["mean_luminance_ratio"]}
    rows = {"cycles": noise_figures(a, [(exr, st["render_time"]) for exr, st in c_runs], c_ref)}
    rows["cycles"]["samples"] = [st["samples"] for _, st in c_runs]
    for m in a.methods:
        runs = [ours_render(a, scene, d, m, "%s_s%d" % (m, s), a.time, s, None) for s in range(1, a.seeds + 1)]
        rows[m] = noise_figures(a, [(exr, st["time"]["prepare"] + st["time"]["render"]) for exr, st in runs], o_ref)
        rows[m]["spp"] = [st.get("spp") for _, st in runs]
    base = rows["cycles"]["noise_x_time"]
    for k, r in rows.items():
        r["speed_vs_cycles"] = base / r["noise_x_time"] if r["noise_x_time"] > 0 else None
    result["rows"] = rows

    fmt = lambda x, f="%.3g": "-" if x is None else f % x
    print("  %-10s %8s %11s %11s %12s %9s %10s" % ("renderer", "time s", "relMSE pair", "relMSE ref",
                                                  "noise x time", "speed", "mean/ref"))
    for k, r in rows.items():
        print("  %-10s %8.2f %11s %11s %12s %9s %10s" % (
            "Cycles" if k == "cycles" else k, r["time"], fmt(r["relmse_pair"]), fmt(r["relmse_vs_ref"]),
            fmt(r["noise_x_time"]), fmt(r["speed_vs_cycles"], "%.2fx"), fmt(r["mean_ratio_vs_ref"], "%.4f")))
    print("  mean ratio, our pt reference / Cycles' reference: %.4f%s" % (
        result["ref_mean_ratio_ours_over_cycles"],
        " (Lambert copies: should be 1 within the references' noise)" if a.lambert else
        " (different BRDFs and spot falloffs: not expected to be 1; see --lambert)"), flush=True)
    return result


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--size", type=int, default=64, help="image side in pixels")
    p.add_argument("--time", type=float, default=20, help="seconds of each run")
    p.add_argument("--ref-time", type=float, default=None, help="seconds of each reference (default 10 x --time)")
    p.add_argument("--seeds", type=int, default=2, help="runs of each renderer/method at --time")
    p.add_argument("--scenes", default=None, help="comma-separated glTF files (default: data/*.gltf)")
    p.add_argument("--methods", default="pt,vsl-cuts", help="our methods, comma-separated")
    p.add_argument("--lambert", action="store_true", help="render Lambert-only copies (see above)")
    p.add_argument("--keep-spot-cosine", action="store_true",
                   help="--lambert: leave Cycles' spot cosine in (to see its effect)")
    p.add_argument("--noise", choices=("pair", "ref"), default="pair",
                   help="noise figure: relMSE(A vs B)/2 of two seeds, or against the renderer's own reference")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default=os.path.join(ROOT, "build", "bench_cycles"))
    p.add_argument("--cli", default=os.path.join(ROOT, "build", "cli", "vslcuts"))
    p.add_argument("--blender", default="blender")
    p.add_argument("--fresh", action="store_true", help="re-render references kept in --out")
    a = p.parse_args()
    if a.ref_time is None:
        a.ref_time = 10 * a.time
    a.methods = [m for m in a.methods.split(",") if m]

    blender = shutil.which(a.blender)
    if not blender:
        print("bench_cycles: skipped: '%s' is not on PATH (Debian 12: apt-get install blender)" % a.blender)
        return 0
    a.blender = blender
    if not os.path.exists(a.cli):
        sys.exit("bench_cycles: %s not found: build the CLI first (or pass --cli)" % a.cli)
    version = run([a.blender, "--version"]).splitlines()
    version = next((l for l in version if l.startswith("Blender")), version[0] if version else "?").strip()
    print("Blender: %s (%s)" % (version, a.blender), flush=True)
    if a.seeds < 2 and a.noise == "pair":
        print("bench_cycles: one seed: the noise figure is the relMSE against the reference", flush=True)
    scenes = a.scenes.split(",") if a.scenes else sorted(glob.glob(os.path.join(ROOT, "data", "*.gltf")))
    for s in scenes:
        if not os.path.exists(s):
            sys.exit("bench_cycles: %s not found" % s)
    os.makedirs(a.out, exist_ok=True)
    script = os.path.join(a.out, "cycles_render.py")
    with open(script, "w") as f:
        f.write(BLENDER_SCRIPT)

    t0 = time.time()
    results = [bench_scene(a, script, s) for s in scenes]
    summary = {"blender": version, "size": a.size, "time": a.time, "ref_time": a.ref_time, "seeds": a.seeds,
               "methods": a.methods, "lambert": a.lambert, "noise": a.noise, "threads": a.threads,
               "wall_seconds": time.time() - t0, "scenes": results}
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print("wrote %s" % os.path.join(a.out, "summary.json"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
