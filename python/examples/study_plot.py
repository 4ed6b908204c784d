"""An error-against-time study from Python, plotted with matplotlib: the path tracer against
progressive and single-light-set VSL and VPL cuts on the glossy room.

    PYTHONPATH=build/python python3 python/examples/study_plot.py

Renders a path-traced reference (kept as study_reference.exr), runs vslcuts.study (the CLI's grid,
its folder in study/, whose relmse_vs_time.png matplotlib draws) and writes study.png with
vslcuts.plot_study. VSLCUTS_EXAMPLE_TINY=1 runs a tiny version (CI)."""
import os

import vslcuts

tiny = os.environ.get("VSLCUTS_EXAMPLE_TINY") == "1"
size = 16 if tiny else 96
scene = vslcuts.load_scene("builtin:glossy_room")
ref = "study_reference.exr"
if not os.path.exists(ref):
    vslcuts.render(scene, "pt", width=size, height=size, **({"spp": 256} if tiny else {"time": 60})).save(ref)
runs = vslcuts.study(scene, ref, methods=["pt", "vsl-cuts", "vpl-cuts"], out="study",
                     pt_times=[0.1, 0.2] if tiny else [1, 2, 4, 8, 16],
                     lights=[300] if tiny else [10_000, 100_000], stochastic=False,
                     progressive_time=0.3 if tiny else 16, quiet=True)

vslcuts.plot_study(runs, "study.png", title="glossy room, %dx%d" % (size, size))
print("%d runs; study.png and study/index.html written" % len(runs))
