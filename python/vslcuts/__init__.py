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
from ._vslcuts import SceneError, Scene, load_scene, methods, builtin_scenes, read_exr, write_exr, write_png
from . import _vslcuts

__all__ = ["SceneError", "Scene", "Render", "load_scene", "render", "methods", "builtin_scenes", "compare",
           "read_exr", "write_exr", "write_png"]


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


def render(scene, method="vsl-cuts", *, width=0, height=0, spp=0, time=0.0, iterations=0, radius_alpha=0.3,
           seed=1, threads=0, aovs=False, quiet=True, **options):
    """Renders `scene` (a Scene or a path / builtin:NAME) with `method`; returns a Render.

    width/height 0: the CLI's default (512 on the long side); spp 0: the method's default;
    time > 0: a time budget (progressive for a many-light method, as `render --time`);
    iterations > 1: that many light sets (progressive). The GIL is released while rendering,
    and Ctrl-C stops it (KeyboardInterrupt)."""
    if not isinstance(scene, Scene):
        scene = load_scene(str(scene))
    return Render(_vslcuts._render(scene, method, width, height, spp, float(time), iterations, float(radius_alpha),
                                   seed, threads, aovs, quiet, **options))


def compare(test, reference):
    """The CLI's metrics (relmse, rmse, mare, ssim, mean_luminance_ratio) of two arrays or EXR paths."""
    t = read_exr(test) if isinstance(test, str) else test
    r = read_exr(reference) if isinstance(reference, str) else reference
    return _vslcuts._compare(t, r)
