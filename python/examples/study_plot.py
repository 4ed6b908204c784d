"""An error-against-time study from Python, plotted with matplotlib: the path tracer against
progressive and single-light-set VSL and VPL cuts on the glossy room.

    PYTHONPATH=build/python python3 python/examples/study_plot.py

Renders a path-traced reference (kept as study_reference.exr), runs vslcuts.study (the CLI's grid,
its folder in study/) and writes study.png. VSLCUTS_EXAMPLE_TINY=1 runs a tiny version (CI)."""
import collections
import os

import matplotlib
if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
    matplotlib.use("Agg")
import matplotlib.pyplot as plt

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

curves = collections.defaultdict(list)
for r in runs:
    if not r["progressive"]:
        curves[r["curve"]].append((r["seconds"], r["relmse"]))
fig, ax = plt.subplots(figsize=(6, 4))
for name, pts in sorted(curves.items()):
    pts.sort()
    ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-" if name == "pt" else "s--", label=name + " (one light set)"
              if name != "pt" else "path tracer")
for r in runs:
    if r["progressive"] and r["iteration_curve"]:
        t, e = zip(*r["iteration_curve"])
        ax.loglog(t, e, "-", label="%s progressive, %d lights" % (r["method"], r["params"]["lights"]))
ax.set_xlabel("seconds")
ax.set_ylabel("relMSE")
ax.set_title("glossy room, %dx%d" % (size, size))
ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig("study.png", dpi=100)
print("%d runs; study.png and study/index.html written" % len(runs))
