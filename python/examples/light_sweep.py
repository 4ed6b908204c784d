"""Time and cut size against the number of lights: the light tree's scaling, plotted.

    PYTHONPATH=build/python python3 python/examples/light_sweep.py

Writes light_sweep.png. VSLCUTS_EXAMPLE_TINY=1 sweeps a tiny version (what CI runs)."""
import os

import matplotlib
if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
    matplotlib.use("Agg")
import matplotlib.pyplot as plt

import vslcuts

tiny = os.environ.get("VSLCUTS_EXAMPLE_TINY") == "1"
size = 24 if tiny else 128
counts = [100, 300, 1_000] if tiny else [1_000, 10_000, 100_000, 300_000]
scene = vslcuts.load_scene("builtin:glossy_room")
rows = []
for n in counts:
    r = vslcuts.render(scene, "vsl-cuts", width=size, height=size, lights=n, spp=1, quiet=True)
    t = r.stats["time"]
    rows.append((n, t["prepare"], t["render"], r.stats["cut"]["average"]))
    print("%8d lights: prepare %.2f s, render %.2f s, cut %.0f" % rows[-1])

fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
a.loglog([r[0] for r in rows], [r[1] for r in rows], "o-", label="prepare (trace, k-NN, tree)")
a.loglog([r[0] for r in rows], [r[2] for r in rows], "s-", label="render")
a.set_xlabel("VSLs")
a.set_ylabel("seconds")
a.legend()
b.semilogx([r[0] for r in rows], [r[3] for r in rows], "o-")
b.set_xlabel("VSLs")
b.set_ylabel("lights per cut (average)")
fig.suptitle("vsl-cuts on the glossy room, %dx%d, 1 spp" % (size, size))
fig.tight_layout()
fig.savefig("light_sweep.png", dpi=100)
