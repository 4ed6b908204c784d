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
import os
import sys
import tempfile

from ._vslcuts import SceneError, Scene, load_scene, methods, builtin_scenes, read_exr, write_exr, write_png
from . import _vslcuts

_SAMPLER_DEFAULT = _vslcuts._default_sampler

__all__ = ["SceneError", "Scene", "Render", "load_scene", "render", "study", "plot_study", "methods",
           "builtin_scenes", "compare", "read_exr", "write_exr", "write_png"]


class Render:
    """One render: .rgb (H, W, 3) float32, .aovs (name -> array; with aovs=True), .stats (the
    run's record, as `--stats`), .params (the parameters, as the EXR header's)."""

    def __init__(self, d):
        self.rgb = d["rgb"]
        self.aovs = d["aovs"]
        self.stats = d["stats"]
        self.params = d["params"]

    def save(self, path, png=True, exposure=0.0):
        """Writes the EXR (and a tone-mapped PNG beside it, as the CLI does)."""
        write_exr(path, self.rgb)
        if png:
            base = path[:-4] if path.lower().endswith(".exr") else path
            write_png(base + ".png", self.rgb, exposure)

    def __repr__(self):
        h, w, _ = self.rgb.shape
        return "<vslcuts.Render %s %dx%d, %d spp>" % (self.params.get("method"), w, h, self.params.get("spp", 0))


def _quiet(quiet, progress):
    # A bar on stderr only when asked for or interactive, and never beside a callback.
    if progress is not None:
        return True
    if quiet is None:
        return not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty())
    return bool(quiet)


def render(scene, method="auto", *, width=0, height=0, spp=0, time=0.0, iterations=0, radius_alpha=0.3,
           seed=0, sampler=None, threads=0, aovs=False, quiet=None, progress=None, max_memory=0, **options):
    """Renders `scene` (a Scene or a path / builtin:NAME) with `method` (default "auto": per image
    tile the path tracer or VSL cuts, whichever a pilot measures the most efficient); returns a Render.

    The defaults are the CLI's: width/height 0 (512 on the long side), spp 0 (the method's), seed 0,
    sampler None (the CLI's --sampler default; "sobol" or "independent");
    time > 0: a time budget (progressive for a many-light method, as `render --time`);
    iterations > 1: that many light sets (progressive). progress=fn(done, total) is called
    at most every 0.2 s and at the end (an exception it raises is raised when the render
    returns); otherwise a bar goes to stderr when it is a terminal, and nothing with quiet=True.
    max_memory > 0 (bytes) lowers the limit of the memory estimate (MemoryError above it). The
    GIL is released while rendering, and Ctrl-C stops it (KeyboardInterrupt). The arrays are the
    renderer's own buffers, handed over without a copy."""
    if not isinstance(scene, Scene):
        scene = load_scene(str(scene))
    return Render(_vslcuts._render(scene, method, width, height, spp, float(time), iterations, float(radius_alpha),
                                   seed, _SAMPLER_DEFAULT if sampler is None else str(sampler), threads, aovs,
                                   _quiet(quiet, progress), progress, float(max_memory),
                                   **options))


def study(scene, reference, *, methods=None, out=None, pt_times=None, lights=None, spps=None, progressive_time=0.0,
          make_reference=0.0, width=0, height=0, radius_alpha=0.3, seed=1, threads=0, quiet=None, plot=True,
          **options):
    """Runs the grid of `vslcuts study` against `reference` (an EXR path) and returns its runs, a
    list of dicts with every field of study.json (name, method, seconds, metrics, params, stats,
    the path tracer's time at equal error, and for progressive runs `iteration_curve`).

    scene: a Scene or a path / builtin:NAME. Method options are keywords as for render(): a
    swept one (cut_error, stochastic, rows, clusters, tree_samples) takes a value or a list (a
    run for each), any other one value for every run whose method uses it. out: the folder for
    study.csv, study.json, the plots and index.html (the CLI's; with plot=True and matplotlib
    installed, relmse_vs_time.png is drawn by vslcuts.plot); None keeps them nowhere.
    progressive_time > 0 adds a progressive run per many-light configuration. make_reference > 0
    renders a missing reference for that many seconds at width x height. Ctrl-C stops it."""
    if not make_reference and not os.path.exists(reference):
        raise FileNotFoundError(reference + ": no such file")
    if out is None:
        with tempfile.TemporaryDirectory(prefix="vslcuts-study-") as tmp:
            return study(scene, reference, methods=methods, out=tmp, pt_times=pt_times, lights=lights, spps=spps,
                         progressive_time=progressive_time, make_reference=make_reference, width=width,
                         height=height, radius_alpha=radius_alpha, seed=seed, threads=threads, quiet=quiet,
                         plot=False, **options)
    if isinstance(methods, str):
        methods = [methods]
    _vslcuts._study(scene, str(reference), float(make_reference), width, height,
                    None if methods is None else list(methods),
                    None if pt_times is None else [float(t) for t in pt_times],
                    None if lights is None else [int(n) for n in lights],
                    None if spps is None else [int(n) for n in spps],
                    float(progressive_time), float(radius_alpha), seed, threads, _quiet(quiet, None), str(out), **options)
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
    t = read_exr(test) if isinstance(test, str) else test
    r = read_exr(reference) if isinstance(reference, str) else reference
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
