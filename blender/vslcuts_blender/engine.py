"""The render engine (bl_idname VSLCUTS), its settings on scene.vslcuts and their panel."""
import threading
import time

import bpy
import numpy as np

from . import convert

METHODS = [
    ("auto", "Auto", "Per image tile the path tracer or VSL cuts, whichever a pilot measures the most efficient"),
    ("pt", "Path tracer", "Unidirectional path tracing with next-event estimation and MIS"),
    ("vsl-cuts", "VSL cuts", "Virtual spherical lights, chosen per pixel by light cuts"),
    ("vpl-cuts", "VPL cuts", "Clamped virtual point lights, chosen per pixel by light cuts"),
]


class VslcutsSettings(bpy.types.PropertyGroup):
    method: bpy.props.EnumProperty(name="Method", items=METHODS, default="auto")
    budget: bpy.props.EnumProperty(
        name="Budget", default="TIME",
        items=[("TIME", "Time", "Render for a time, progressively (new lights each iteration)"),
               ("SAMPLES", "Samples", "Render a number of iterations of a number of samples")])
    time: bpy.props.FloatProperty(name="Seconds", default=10.0, min=0.1, max=1e6)
    samples: bpy.props.IntProperty(name="Samples", description="Samples per pixel (of each iteration)",
                                   default=16, min=1, max=1 << 20)
    iterations: bpy.props.IntProperty(name="Iterations", description="Light sets (many-light methods)",
                                      default=1, min=1, max=1 << 16)
    lights: bpy.props.IntProperty(name="Lights", description="Virtual lights per light set", default=10000,
                                  min=1, max=1 << 26)
    max_depth: bpy.props.IntProperty(name="Max depth", description="Longest path (1: direct light only; -1: unlimited)",
                                     default=-1, min=-1, max=1000)
    seed: bpy.props.IntProperty(name="Seed", default=0, min=0)
    threads: bpy.props.IntProperty(name="Threads", description="0: all cores", default=0, min=0, max=4096)
    albedo_pass: bpy.props.BoolProperty(name="Albedo pass", description="An Albedo pass (the surfaces' albedo)",
                                        default=False)


def _to_rect(image, channels=4):
    """(H, W, C) top row first as Blender's pass rectangle: (H * W, channels), bottom row first
    (a fourth channel, alpha, is 1)."""
    h, w, c = image.shape
    out = np.ones((h, w, channels), np.float32)
    out[..., :min(c, channels)] = image[::-1, :, :min(c, channels)]
    return out.reshape(-1, channels)


def _passes(scene, layer):
    """The passes beside Combined: (Blender's name, vslcuts's AOV, channels, channel ids, type)."""
    out = []
    if layer.use_pass_z:
        out.append(("Depth", "depth", 1, "Z", "VALUE"))
    if layer.use_pass_normal:
        out.append(("Normal", "normal", 3, "XYZ", "VECTOR"))
    if scene.vslcuts.albedo_pass:
        out.append(("Albedo", "albedo", 3, "RGB", "COLOR"))
    return out


def stop_requested(engine):
    """Esc in the render window (RenderEngine.test_break). A module function, so that the
    headless test can press Esc (tests/blender/test_addon.py replaces it)."""
    return engine.test_break()


class VslcutsRenderEngine(bpy.types.RenderEngine):
    bl_idname = "VSLCUTS"
    bl_label = "vslcuts"
    bl_use_preview = False
    bl_use_postprocess = True

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", "COLOR")
        for name, _, channels, ids, kind in _passes(scene, renderlayer):
            self.register_pass(scene, renderlayer, name, channels, ids, kind)

    def render(self, depsgraph):
        scene = depsgraph.scene
        s = scene.vslcuts
        scale = scene.render.resolution_percentage / 100.0
        width, height = int(scene.render.resolution_x * scale), int(scene.render.resolution_y * scale)
        try:
            import vslcuts
        except ImportError as e:
            self.report({"ERROR"}, "vslcuts: the Python module is not importable by Blender's Python (%s); set "
                        "PYTHONPATH to the build's build/python or pip install it" % e)
            return
        t0 = time.monotonic()
        d, notes = convert.convert(depsgraph, width, height)
        if notes:
            self.report({"WARNING"}, "vslcuts: " + "; ".join(notes))
        try:
            loaded = vslcuts.load_dict(d, default_light=False)
        except Exception as e:  # a scene the renderer refuses: say why, render nothing
            self.report({"ERROR"}, "vslcuts: %s" % e)
            return
        passes = _passes(scene, depsgraph.view_layer)
        kw = dict(width=width, height=height, seed=s.seed, threads=s.threads, max_depth=s.max_depth, quiet=True,
                  aovs=bool(passes))
        if s.method != "pt":
            kw["lights"] = s.lights
        if s.budget == "TIME":
            kw["time"] = s.time
        else:
            kw["spp"] = s.samples
            if s.method != "pt":
                kw["iterations"] = s.iterations
        result = self.begin_result(0, 0, width, height)
        combined = result.layers[0].passes["Combined"]
        cancel = threading.Event()
        state = {"image": None, "info": None, "render": None, "error": None, "shown": None}

        def on_iteration(image, info):
            state["image"], state["info"] = image, info

        def work():
            try:
                state["render"] = vslcuts.render(loaded, s.method, cancel=cancel, on_iteration=on_iteration, **kw)
            except Exception as e:  # raised again on the engine's thread
                state["error"] = e

        worker = threading.Thread(target=work, name="vslcuts render")
        worker.start()
        # The engine's thread owns the render result: it shows each iteration's mean as it
        # arrives and turns Esc (test_break) into the render's cancel event.
        while worker.is_alive():
            worker.join(0.1)
            if stop_requested(self):
                cancel.set()
            image = state["image"]
            if image is not None and image is not state["shown"]:
                state["shown"] = image
                combined.rect = _to_rect(image)
                self.update_result(result)
                info = state["info"]
                self.update_stats("", "vslcuts %s | iteration %d, %d spp | %.1f s" % (
                    s.method, info["iteration"] + 1, info["spp"], time.monotonic() - t0))
        if state["error"] is not None:
            self.end_result(result)
            self.report({"ERROR"}, "vslcuts: %s" % state["error"])
            return
        r = state["render"]
        combined.rect = _to_rect(r.rgb)
        # The AOVs as passes: depth as the renderer measures it (distance along the camera ray),
        # normals in world space, the albedo.
        for name, aov, channels, _, _ in passes:
            p = result.layers[0].passes.find_by_name(name, "")
            if p is not None and aov in r.aovs:
                p.rect = _to_rect(r.aovs[aov], channels)
        self.end_result(result)
        spp = r.params.get("spp", 0)
        self.update_stats("", "vslcuts %s | %d spp | %.1f s%s" % (
            r.params.get("method", s.method), spp, time.monotonic() - t0,
            " | stopped" if r.stats.get("interrupted") else ""))


class VSLCUTS_PT_settings(bpy.types.Panel):
    bl_label = "vslcuts"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    COMPAT_ENGINES = {"VSLCUTS"}

    @classmethod
    def poll(cls, context):
        return context.engine == "VSLCUTS"

    def draw(self, context):
        s = context.scene.vslcuts
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "method")
        layout.prop(s, "budget")
        if s.budget == "TIME":
            layout.prop(s, "time")
        else:
            layout.prop(s, "samples")
            if s.method != "pt":
                layout.prop(s, "iterations")
        if s.method != "pt":
            layout.prop(s, "lights")
        layout.prop(s, "max_depth")
        layout.prop(s, "seed")
        layout.prop(s, "threads")
        layout.prop(s, "albedo_pass")


# The stock panels that apply to this engine too (resolution, output, colour management).
_SHARED_PANELS = ("RENDER_PT_format", "RENDER_PT_output", "RENDER_PT_color_management")
CLASSES = (VslcutsSettings, VslcutsRenderEngine, VSLCUTS_PT_settings)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.vslcuts = bpy.props.PointerProperty(type=VslcutsSettings)
    for name in _SHARED_PANELS:
        panel = getattr(bpy.types, name, None)
        if panel is not None and hasattr(panel, "COMPAT_ENGINES"):
            panel.COMPAT_ENGINES.add("VSLCUTS")


def unregister():
    for name in _SHARED_PANELS:
        panel = getattr(bpy.types, name, None)
        if panel is not None and hasattr(panel, "COMPAT_ENGINES"):
            panel.COMPAT_ENGINES.discard("VSLCUTS")
    del bpy.types.Scene.vslcuts
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
