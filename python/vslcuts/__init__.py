"""vslcuts from Python: load a scene, render it with any registered method, get NumPy arrays.

    import vslcuts
    scene = vslcuts.load_scene("builtin:cornell_glossy")
    r = vslcuts.render(scene, "vsl-cuts", width=128, height=128, lights=10_000, cut_error=0.02)
    r.rgb            # (H, W, 3) float32
    r.stats          # the record `vslcuts render --stats` writes
    r.save("out.exr")

Method options are keywords named as the CLI's options with underscores (`cut_error` for
`--cut-error`); `vslcuts.methods()` lists them per method, from the same registry rows the CLI
reads. An unknown keyword is a TypeError; one the method does not use is a warning.
"""
import json
import math
import numbers
import os
import sys
import tempfile
import warnings

try:
    import numpy as np
except ImportError as e:  # the module imports in any CPython 3.11, but its arrays need NumPy
    raise ImportError("vslcuts needs NumPy, which %s does not have; the build targets the interpreter it found "
                      "(Debian's /usr/bin/python3 with python3-numpy)" % sys.executable) from e

from ._vslcuts import SceneError, Scene, Cancelled, LightSet, builtin_scenes
from . import _vslcuts
from . import scene_dict  # noqa: E402  (load_dict; it imports Camera from here when called)

_SAMPLER_DEFAULT = _vslcuts._default_sampler
__version__ = _vslcuts.__version__

__all__ = ["SceneError", "Cancelled", "Scene", "Camera", "Render", "LightSet", "load_scene", "load_dict", "trace_lights", "render", "study", "plot_study", "methods",
           "builtin_scenes", "compare", "read_exr", "write_exr", "write_png", "__version__"]


# Arguments are checked here, with Python's names and the CLI's ranges, before the core sees them:
# a wrong type is a TypeError naming the argument, a value out of range a ValueError.
def _path(name, v, function):
    """A str or os.PathLike as a str."""
    if isinstance(v, (str, os.PathLike)):
        return os.fspath(v)
    raise TypeError("%s(): %s must be a path (str or os.PathLike), not %s" % (function, name, type(v).__name__))


def _int(name, v, lo, hi, function, note=""):
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise TypeError("%s(): %s must be an integer, not %s (%r)" % (function, name, type(v).__name__, v))
    v = int(v)
    if not lo <= v <= hi:
        raise ValueError("%s(): %s must be %s, got %d%s" % (
            function, name, "at least %d" % lo if hi >= 2 ** 62 else "in [%d, %d]" % (lo, hi), v, note))
    return v


def _real(name, v, lo, hi, function, note=""):
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise TypeError("%s(): %s must be a number, not %s (%r)" % (function, name, type(v).__name__, v))
    v = float(v)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError("%s(): %s must be a finite number in [%g, %g], got %r%s" % (function, name, lo, hi, v, note))
    return v


def _plain(v):
    """NumPy scalars (and lists of them) as Python's own bool, int and float."""
    if isinstance(v, (list, tuple)):
        return type(v)(_plain(x) for x in v)
    item = getattr(v, "item", None)
    if item is not None and type(v).__module__ == "numpy" and getattr(v, "ndim", 1) == 0:
        return item()
    return v


def methods():
    """The registered methods, each a dict (name, summary, options), each option a dict (key, name
    as the CLI spells it, type, choices, default as a Python value, help): the CLI's registry."""
    return _vslcuts.methods()


def load_scene(scene, **options):
    """Loads a glTF file (a str or os.PathLike), a built-in scene by name ("cornell_box", as
    builtin_scenes() lists them) or "builtin:NAME". Keyword options are the CLI's scene options
    (env_color, env, env_scale, env_rotate, light_sampler, solid_angle_min, max_texture_pixels,
    default_light, allow_outside_paths). Raises FileNotFoundError or SceneError."""
    f = "load_scene"
    path = _path("scene", scene, f)
    options = {k: _plain(v) for k, v in options.items()}
    known = ("env_color", "env", "env_scale", "env_rotate", "light_sampler", "solid_angle_min", "max_texture_pixels",
             "default_light", "allow_outside_paths")
    for k in options:
        if k not in known:
            raise TypeError("load_scene() got an unexpected keyword argument %r (scene options: %s)" % (k, ", ".join(known)))
    o = options
    if o.get("env") is not None:
        o["env"] = _path("env", o["env"], f)
    if o.get("env_color") is not None:
        c = o["env_color"]
        if isinstance(c, (str, bytes)) or not hasattr(c, "__len__") or len(c) != 3:
            raise TypeError("load_scene(): env_color must be three numbers (R, G, B), not %r" % (c,))
        o["env_color"] = [_real("env_color", _plain(x), 0.0, 1e30, f) for x in c]
    if "env_scale" in o:
        o["env_scale"] = _real("env_scale", o["env_scale"], 0.0, 1e30, f)
    if "env_rotate" in o:
        o["env_rotate"] = _real("env_rotate", o["env_rotate"], -1e6, 1e6, f, " (degrees)")
    if o.get("solid_angle_min") is not None:
        v = o["solid_angle_min"]
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise TypeError("load_scene(): solid_angle_min must be a number, not %s" % type(v).__name__)
        if not v >= 0:
            raise ValueError("load_scene(): solid_angle_min must be >= 0 (inf: always by area), got %r" % (v,))
        o["solid_angle_min"] = float(v)
    if o.get("max_texture_pixels") is not None:
        o["max_texture_pixels"] = _int("max_texture_pixels", o["max_texture_pixels"], 1, 2 ** 62, f)
    if "light_sampler" in o and o["light_sampler"] not in ("auto", "power", "tree"):
        raise ValueError("load_scene(): light_sampler must be 'auto', 'power' or 'tree', got %r" % (o["light_sampler"],))
    for k in ("default_light", "allow_outside_paths"):
        if k in o and not isinstance(o[k], bool):
            raise TypeError("load_scene(): %s must be a bool, not %s" % (k, type(o[k]).__name__))
    if not path.startswith("builtin:") and not os.path.exists(path):
        if path in builtin_scenes():
            path = "builtin:" + path
        elif os.path.basename(path) == path and not path.lower().endswith((".gltf", ".glb")):
            raise FileNotFoundError("%s: no such file (built-in scenes: %s)" % (path, ", ".join(builtin_scenes())))
    return _vslcuts.load_scene(path, **options)


def load_dict(scene, **options):
    """A scene from a dict of meshes (NumPy arrays), materials, lights, a camera and an
    environment colour, as vslcuts.scene_dict describes; keyword options as load_scene's. The
    dict is written as a glTF document and loaded by the glTF loader, so the same scene written
    as glTF renders the same image. vslcuts.scene_dict.write_gltf(d, path) writes that file."""
    from . import scene_dict
    env = scene.get("environment") if isinstance(scene, dict) else None
    if env is not None:
        options.setdefault("env_color", [float(c) for c in np.asarray(env, dtype=np.float64).reshape(-1)])
    return load_scene(scene_dict.write_gltf(scene), **options)


def read_exr(path, layers=False):
    """The main RGB (or Y) layer of an EXR file as an (H, W, C) float32 array; with layers=True
    a tuple (that array, {layer name: array} of the other layers, {attribute: text} of the
    header's string attributes, e.g. "vslcuts/params"). Render.load gives a Render."""
    path = _path("path", path, "read_exr")
    return _vslcuts._read_exr_layers(path) if layers else _vslcuts.read_exr(path)


def write_exr(path, rgb):
    """Writes an (H, W, 3) or (H, W, 1) array as a float32 EXR."""
    return _vslcuts.write_exr(_path("path", path, "write_exr"), rgb)


def write_png(path, rgb, exposure=0.0):
    """Writes a tone-mapped 8-bit PNG (exposure in stops, then sRGB)."""
    return _vslcuts.write_png(_path("path", path, "write_png"), rgb, _real("exposure", exposure, -100, 100, "write_png"))


class Render:
    """One render: .rgb (H, W, 3) float32, .aovs (name -> array; with aovs=True), .stats (the
    run's record, as `--stats`), .params (the parameters, as the EXR header's)."""

    def __init__(self, d):
        self.rgb = d["rgb"]
        self.aovs = d["aovs"]
        self.stats = d["stats"]
        self.params = d["params"]

    def save(self, path, png=True, exposure=0.0):
        """Writes the EXR as the CLI does: RGB, the AOV layers, and the parameters in its header
        (`vslcuts/params`); and a tone-mapped PNG beside it. Render.load reads it back."""
        path = _path("path", path, "save")
        _vslcuts._write_render(path, self.rgb, self.aovs, json.dumps(self.params))
        if png:
            base = path[:-4] if path.lower().endswith(".exr") else path
            write_png(base + ".png", self.rgb, exposure)

    @classmethod
    def load(cls, path):
        """A render from an EXR that `vslcuts render` or Render.save wrote: .rgb, .aovs (its
        other layers), .params (its header's record; {} without one) and .stats ({}: the EXR
        does not hold them)."""
        rgb, aovs, attributes = _vslcuts._read_exr_layers(_path("path", path, "Render.load"))
        try:
            params = json.loads(attributes.get("vslcuts/params", "{}"))
        except ValueError:
            params = {}
        return cls({"rgb": rgb, "aovs": aovs, "stats": {}, "params": params if isinstance(params, dict) else {}})

    def _repr_png_(self):
        """The tone-mapped image as PNG bytes, for inline display in a notebook."""
        with tempfile.TemporaryDirectory(prefix="vslcuts-png-") as tmp:
            path = os.path.join(tmp, "render.png")
            write_png(path, self.rgb)
            with open(path, "rb") as f:
                return f.read()

    def __repr__(self):
        h, w, _ = self.rgb.shape
        return "<vslcuts.Render %s %dx%d, %d spp>" % (self.params.get("method"), w, h, self.params.get("spp", 0))


class Camera:
    """A pinhole camera for render(camera=...), in glTF's conventions (it looks down its -Z, +Y
    up): Camera(position, target, up=(0, 1, 0), yfov_degrees=45), or Camera.from_matrix(m) with
    m the 4x4 camera-to-world matrix (NumPy, rows as printed: m[:3, 3] is the position).
    aspect_ratio 0 takes the image's. The light sampler's pilot keeps the choice it made for the
    scene's own camera."""

    def __init__(self, position, target, up=(0.0, 1.0, 0.0), yfov_degrees=45.0, aspect_ratio=0.0):
        p, t, u = (np.asarray(_plain(v), dtype=np.float64).reshape(3) for v in (position, target, up))
        f = t - p
        if not np.all(np.isfinite(np.concatenate([p, t, u]))) or np.linalg.norm(f) == 0:
            raise ValueError("Camera(): position and target must be finite and apart")
        f /= np.linalg.norm(f)
        r = np.cross(f, u)
        if np.linalg.norm(r) < 1e-9:
            raise ValueError("Camera(): up must not be parallel to the view direction")
        r /= np.linalg.norm(r)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = r, np.cross(r, f), -f, p
        self._set(m, yfov_degrees, aspect_ratio)

    @classmethod
    def from_matrix(cls, matrix, yfov_degrees=45.0, aspect_ratio=0.0):
        c = cls.__new__(cls)
        m = np.asarray(matrix, dtype=np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise ValueError("Camera.from_matrix(): a finite 4x4 matrix, got shape %s" % (m.shape,))
        c._set(m, yfov_degrees, aspect_ratio)
        return c

    @classmethod
    def of_scene(cls, scene):
        """The scene's own camera (as it renders without one)."""
        cam = scene.info["camera"]
        m = np.asarray(cam["matrix"], dtype=np.float64).reshape(4, 4).T  # stored column-major
        return cls.from_matrix(m, cam["yfov_degrees"], cam["aspect_ratio"])

    def _set(self, m, yfov_degrees, aspect_ratio):
        self.matrix = m
        self.yfov_degrees = _real("yfov_degrees", _plain(yfov_degrees), 1e-3, 179.0, "Camera")
        self.aspect_ratio = _real("aspect_ratio", _plain(aspect_ratio), 0.0, 1e4, "Camera")

    def _native(self):
        # Column-major float32 values (glTF's node matrix order), the field of view in radians
        # as float32 of the float64, as the glTF loader reads them.
        cols = [float(np.float32(v)) for v in self.matrix.T.reshape(16)]
        return cols, float(np.float32(math.radians(self.yfov_degrees))), float(self.aspect_ratio)

    def __repr__(self):
        return "<vslcuts.Camera at (%.3g, %.3g, %.3g), %.3g degrees>" % (tuple(self.matrix[:3, 3]) + (self.yfov_degrees,))


def _quiet(quiet, progress):
    # A bar on stderr only when asked for or interactive, and never beside a callback.
    if progress is not None:
        return True
    if quiet is None:
        return not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty())
    return bool(quiet)


def render(scene, method="auto", *, width=0, height=0, spp=0, time=0.0, iterations=0, radius_alpha=0.3,
           seed=0, sampler=None, threads=0, max_depth=-1, rr_depth=3, aovs=False, quiet=None, progress=None,
           cancel=None, on_iteration=None, camera=None, light_set=None, reference=None, max_memory=0, force=False,
           **options):
    """Renders `scene` (a Scene or a path / builtin:NAME) with `method` (default "auto": per image
    tile the path tracer or VSL cuts, whichever a pilot measures the most efficient); returns a Render.

    The defaults are the CLI's: width/height 0 (512 on the long side), spp 0 (the method's), seed 0,
    sampler None (the CLI's --sampler default; "sobol" or "independent");
    time > 0: a time budget (progressive for a many-light method, as `render --time`);
    iterations > 1: that many light sets (progressive); max_depth the longest path (pbrt's
    meaning, 1: direct light only; -1 unlimited) and rr_depth where Russian roulette starts, as
    --max-depth and --rr-depth. progress=fn(done, total) is called at most every 0.2 s and at
    the end; otherwise a bar goes to stderr when it is a terminal, and nothing with quiet=True.

    Stopping early: cancel=a threading.Event (anything with is_set()) set from any thread, or a
    progress callback that returns False, stops the render within about a tile, and render()
    returns the image so far with stats["interrupted"] True (as the CLI writes its partial
    image); stopped before the first pass, while the lights are prepared, it raises Cancelled.
    An exception the callback raises also stops it, and is raised. on_iteration=fn(image, info)
    is called after each iteration of a progressive render (a time budget or iterations > 1 on
    a many-light method or auto) with the mean image so far, a copy, and {iteration, spp,
    elapsed}: a live view; it stops the render as the progress callback does. Ctrl-C stops it and raises
    KeyboardInterrupt. Stopping is process-wide: it stops every render running at that moment.
    light_set=a vslcuts.LightSet (trace_lights) renders a many-light method with those lights
    in place of its own: the image is the one render() gives without it on the set's seed, and
    several gatherers share one set. Its count and seed are the set's; its other tracing options
    must be the set's (ValueError otherwise); one light set, so not progressive.
    camera=a vslcuts.Camera renders through it in place of the scene's (renders of one Scene
    with their own cameras then run one at a time).
    reference=an (H, W, 3) array or EXR path: each progressive iteration's relMSE and mean ratio
    against it go into stats["iterations"], as `render --reference`.
    max_memory > 0 (bytes) lowers the limit of the memory estimate (MemoryError above it);
    force=True renders what the estimate refuses (--force). The GIL is released while
    rendering. The arrays are the renderer's own buffers, handed over
    without a copy."""
    f = "render"
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    if not isinstance(method, str):
        raise TypeError("render(): method must be a str, not %s" % type(method).__name__)
    width = _int("width", _plain(width), 0, 1 << 15, f, " (0: 512 on the long side)")
    height = _int("height", _plain(height), 0, 1 << 15, f, " (0: from width and the camera's aspect)")
    spp = _int("spp", _plain(spp), 0, 1 << 24, f, " (0: the method's default)")
    time = _real("time", _plain(time), 0.0, 1e7, f, " (seconds; 0: no budget)")
    iterations = _int("iterations", _plain(iterations), 0, 1 << 20, f)
    radius_alpha = _real("radius_alpha", _plain(radius_alpha), 1e-3, 0.999, f)
    seed = _int("seed", _plain(seed), 0, 2 ** 64 - 1, f)
    threads = _int("threads", _plain(threads), 0, 4096, f, " (0: all cores)")
    max_depth = _int("max_depth", _plain(max_depth), -1, _vslcuts._max_bounces, f, " (-1: unlimited)")
    rr_depth = _int("rr_depth", _plain(rr_depth), 1, 1 << 20, f)
    max_memory = _real("max_memory", _plain(max_memory), 0.0, 1e18, f, " (bytes; 0: the default limit)")
    sampler = _SAMPLER_DEFAULT if sampler is None else sampler
    if sampler not in ("sobol", "independent"):
        raise ValueError("render(): sampler must be 'sobol' or 'independent', got %r" % (sampler,))
    if on_iteration is not None and not callable(on_iteration):
        raise TypeError("render(): on_iteration must be callable fn(image, info), not %s" % type(on_iteration).__name__)
    if progress is not None and not callable(progress):
        raise TypeError("render(): progress must be callable fn(done, total), not %s" % type(progress).__name__)
    if cancel is not None and not callable(getattr(cancel, "is_set", None)):
        raise TypeError("render(): cancel must be a threading.Event (anything with is_set()), not %s" %
                        type(cancel).__name__)
    if reference is not None:
        reference = read_exr(reference) if isinstance(reference, (str, os.PathLike)) else np.asarray(reference, np.float32)
        if reference.ndim != 3 or reference.shape[2] != 3:
            raise ValueError("render(): reference must be an (H, W, 3) image, got shape %s" % (reference.shape,))
    if not isinstance(_plain(force), bool):
        raise TypeError("render(): force must be a bool, not %s" % type(force).__name__)
    if light_set is not None and not isinstance(light_set, LightSet):
        raise TypeError("render(): light_set must be a vslcuts.LightSet (trace_lights), not %s" % type(light_set).__name__)
    if camera is not None and not isinstance(camera, Camera):
        raise TypeError("render(): camera must be a vslcuts.Camera, not %s" % type(camera).__name__)
    options = {k: _plain(v) for k, v in options.items()}
    return Render(_vslcuts._render(scene, method, width, height, spp, time, iterations, radius_alpha, seed, sampler,
                                   threads, max_depth, rr_depth, bool(aovs), _quiet(quiet, progress), progress, cancel,
                                   max_memory, bool(_plain(force)), None if camera is None else camera._native(),
                                   light_set, on_iteration, reference, **options))


def trace_lights(scene, count=10000, kind="vsl", *, seed=0, max_depth=-1, rr_depth=3, threads=0, **options):
    """Traces the virtual lights a many-light method of `kind` ("vsl" or "vpl") would trace for
    render(scene, ..., lights=count, seed=seed, **options), once: a LightSet. Its arrays are
    read-only views of the lights (positions, normals and flux (N, 3) float32, radii (N,)
    float32, 0 for VPLs, depth (N,) uint16: scattering vertices on the light path, 1 = the first
    hit), and render(..., light_set=s) renders any gatherer of that kind on them (vsl-cuts,
    vsl-mrcs, vsl-tree, vsl), each image the same as that method's own render on the seed.
    Options are the tracing's (vsl_k, sharp_alpha, ...)."""
    f = "trace_lights"
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    kinds = sorted({m["kind"] for m in _vslcuts.methods() if m.get("kind")})  # the registry's light kinds
    if kind not in kinds:
        raise ValueError("trace_lights(): kind must be one of %s, got %r" % (", ".join(repr(k) for k in kinds), kind))
    count = _int("count", _plain(count), 1, 1 << 40, f)
    seed = _int("seed", _plain(seed), 0, 2 ** 64 - 1, f)
    max_depth = _int("max_depth", _plain(max_depth), -1, _vslcuts._max_bounces, f, " (-1: unlimited)")
    rr_depth = _int("rr_depth", _plain(rr_depth), 1, 1 << 20, f)
    threads = _int("threads", _plain(threads), 0, 4096, f, " (0: all cores)")
    options = {k: _plain(v) for k, v in options.items()}
    return _vslcuts._trace_lights(scene, kind, seed, threads, max_depth, rr_depth, lights=count, **options)


def study(scene, reference, *, methods=None, out=None, pt_times=None, lights=None, spps=None, progressive_time=0.0,
          make_reference=0.0, width=0, height=0, radius_alpha=0.3, seed=1, sampler=None, max_depth=-1, rr_depth=3,
          threads=0, quiet=None, plot=True, **options):
    """Runs the grid of `vslcuts study` against `reference` (an EXR path) and returns its runs, a
    list of dicts with every field of study.json: name, method, curve, seconds, params, the
    metrics relmse, rmse, mare, ssim and mean_luminance_ratio, warnings, stats, progressive;
    pt_seconds_at_equal_error, pt_equal_error_extrapolated and speedup_vs_pt where the path
    tracer's curve reaches the run's error; and for progressive runs `iteration_curve`.
    reference: an EXR path or an (H, W, 3) array.

    scene: a Scene or a path / builtin:NAME. Method options are keywords as for render(): a
    swept one (cut_error, stochastic, rows, clusters, tree_samples) takes a value or a list (a
    run for each), any other one value for every run whose method uses it. out: the folder for
    study.csv, study.json, the plots and index.html (the CLI's; with plot=True and matplotlib
    installed, relmse_vs_time.png is drawn by vslcuts.plot); None keeps them nowhere.
    progressive_time > 0 adds a progressive run per many-light configuration. make_reference > 0
    renders a missing reference for that many seconds at width x height. sampler, max_depth and
    rr_depth are every run's, as for render() (a reference made here takes the same max_depth
    and rr_depth). Ctrl-C stops it."""
    f = "study"
    width = _int("width", _plain(width), 0, 1 << 15, f)
    height = _int("height", _plain(height), 0, 1 << 15, f)
    seed = _int("seed", _plain(seed), 0, 2 ** 64 - 1, f)
    max_depth = _int("max_depth", _plain(max_depth), -1, _vslcuts._max_bounces, f, " (-1: unlimited)")
    rr_depth = _int("rr_depth", _plain(rr_depth), 1, 1 << 20, f)
    sampler = _SAMPLER_DEFAULT if sampler is None else sampler
    if sampler not in ("sobol", "independent"):
        raise ValueError("study(): sampler must be 'sobol' or 'independent', got %r" % (sampler,))
    threads = _int("threads", _plain(threads), 0, 4096, f, " (0: all cores)")
    radius_alpha = _real("radius_alpha", _plain(radius_alpha), 1e-3, 0.999, f)
    progressive_time = _real("progressive_time", _plain(progressive_time), 0.0, 1e7, f)
    make_reference = _real("make_reference", _plain(make_reference), 0.0, 1e7, f)

    def listed(name, v, check):
        if v is None:
            return None
        if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
            raise TypeError("study(): %s must be a list, not %s" % (name, type(v).__name__))
        return [check(name, _plain(x)) for x in v]
    pt_times = listed("pt_times", pt_times, lambda n, x: _real(n, x, 1e-6, 1e7, f, " (seconds)"))
    lights = listed("lights", lights, lambda n, x: _int(n, x, 1, 1 << 40, f))
    spps = listed("spps", spps, lambda n, x: _int(n, x, 1, 1 << 24, f))
    def name(n, x):
        if not isinstance(x, str):
            raise TypeError("study(): methods must be names (str), not %s" % type(x).__name__)
        return x
    if methods is not None and not isinstance(methods, str):
        methods = listed("methods", methods, name)
    if isinstance(reference, np.ndarray):
        # An array reference: written as an EXR for the study's runs to compare against.
        if out is None:
            with tempfile.TemporaryDirectory(prefix="vslcuts-study-") as tmp:
                return study(scene, reference, methods=methods, out=tmp, pt_times=pt_times, lights=lights, spps=spps,
                             progressive_time=progressive_time, width=width, height=height,
                             radius_alpha=radius_alpha, seed=seed, sampler=sampler, max_depth=max_depth,
                             rr_depth=rr_depth, threads=threads, quiet=quiet, plot=False, **options)
        os.makedirs(_path("out", out, "study"), exist_ok=True)
        path = os.path.join(os.fspath(out), "reference.exr")
        write_exr(path, reference)
        reference = path
    reference = _path("reference", reference, "study")
    if os.path.exists(reference) and (width or height):
        warnings.warn("study(): width and height size a reference made here; the existing reference's size is used")
        width = height = 0
    if out is not None:
        out = _path("out", out, "study")
    if not isinstance(scene, Scene):
        scene = _path("scene", scene, "study")
    options = {k: _plain(v) for k, v in options.items()}
    if not make_reference and not os.path.exists(reference):
        raise FileNotFoundError(reference + ": no such file")
    if out is None:
        with tempfile.TemporaryDirectory(prefix="vslcuts-study-") as tmp:
            return study(scene, reference, methods=methods, out=tmp, pt_times=pt_times, lights=lights, spps=spps,
                         progressive_time=progressive_time, make_reference=make_reference, width=width,
                         height=height, radius_alpha=radius_alpha, seed=seed, sampler=sampler,
                         max_depth=max_depth, rr_depth=rr_depth, threads=threads, quiet=quiet, plot=False, **options)
    if isinstance(methods, str):
        methods = [methods]
    _vslcuts._study(scene, str(reference), float(make_reference), width, height,
                    None if methods is None else list(methods),
                    None if pt_times is None else [float(t) for t in pt_times],
                    None if lights is None else [int(n) for n in lights],
                    None if spps is None else [int(n) for n in spps],
                    float(progressive_time), float(radius_alpha), seed, sampler, max_depth, rr_depth, threads,
                    _quiet(quiet, None), str(out), **options)
    with open(os.path.join(str(out), "study.json")) as f:
        result = json.load(f)
    if plot:
        _plot_report(result, str(out))
    return result["runs"]


def plot_study(study, path=None, ax=None, title=None):
    """Draws a study's relMSE against time with matplotlib and returns the Figure (writes `path`
    when given): `study` is a folder, a study.json, or the runs study() returns. See vslcuts.plot."""
    # Imported on first use: matplotlib is optional, and `python3 -m vslcuts.plot` runs the module.
    from .plot import plot_study as draw
    return draw(study, path, ax, title)


def _plot_report(result, out):
    # The report's PNG drawn by matplotlib where it is installed (it reads better than the
    # renderer's own rasterised PNG: anti-aliased lines, a legend); the SVG stays the renderer's.
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return
    from .plot import plot_study
    plot_study(result, os.path.join(out, "relmse_vs_time.png"))


def compare(test, reference):
    """The CLI's metrics (relmse, rmse, mare, ssim, mean_luminance_ratio) of two arrays or EXR paths."""
    t = read_exr(test) if isinstance(test, (str, os.PathLike)) else test
    r = read_exr(reference) if isinstance(reference, (str, os.PathLike)) else reference
    return _vslcuts._compare(t, r)


def _options_doc():
    # The method options' keywords with their help, from the registry rows (as `render --help`).
    seen, lines = set(), []
    for m in methods():
        for o in m["options"]:
            if o["key"] in seen:
                continue
            seen.add(o["key"])
            kind = o["type"] + (" " + "|".join(o["choices"]) if o.get("choices") else "")
            lines.append("    %s (%s, default %s): %s" % (o["key"], kind, o["default"], o["help"]))
    return "\n\nMethod options (keywords; vslcuts.methods() says which method uses which):\n" + "\n".join(lines)


render.__doc__ += _options_doc()
study.__doc__ += _options_doc()
