"""Quick start: the glossy room rendered with VSL cuts, saved as EXR + PNG and shown.

    PYTHONPATH=build/python python3 python/examples/quick_start.py

VSLCUTS_EXAMPLE_TINY=1 renders a tiny version (what CI runs)."""
import os

import numpy as np

import vslcuts

tiny = os.environ.get("VSLCUTS_EXAMPLE_TINY") == "1"
size = 32 if tiny else 256
scene = vslcuts.load_scene("builtin:glossy_room")
r = vslcuts.render(scene, "vsl-cuts", width=size, height=size, lights=2_000 if tiny else 100_000, spp=1 if tiny else 4)
print(r, "- %.2f s to prepare, %.2f s to render, %.0f lights per cut on average"
      % (r.stats["time"]["prepare"], r.stats["time"]["render"], r.stats["cut"]["average"]))
r.save("glossy_room.exr")  # and glossy_room.png beside it, as the CLI writes them

try:
    import matplotlib
    if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: see glossy_room.png")
else:
    shown = np.clip(r.rgb / (1 + r.rgb), 0, 1) ** (1 / 2.2)  # Reinhard, then display gamma
    plt.imshow(shown)
    plt.axis("off")
    plt.title("glossy room, vsl-cuts, %d lights" % r.params["lights"])
    plt.savefig("glossy_room_shown.png", dpi=100, bbox_inches="tight")
    if matplotlib.get_backend().lower() != "agg":
        plt.show()
