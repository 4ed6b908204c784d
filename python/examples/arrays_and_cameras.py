"""A scene built from NumPy arrays, a turntable of cameras, and error against time for three
gatherers on one shared light set.

    PYTHONPATH=build/python /usr/bin/python3 python/examples/arrays_and_cameras.py

Writes turntable_*.png and error_vs_time.png. VSLCUTS_EXAMPLE_TINY=1 runs a tiny version (what
CI runs)."""
import math
import os

import matplotlib
if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import vslcuts

tiny = os.environ.get("VSLCUTS_EXAMPLE_TINY") == "1"
size = 24 if tiny else 160


def box(lo, hi):
    """The 12 triangles of an axis-aligned box, facing out."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    p = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], np.float32)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return p, np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], np.uint32)


# A floor, a glossy block and a matte one, lit by a spot and a warm emitting panel.
floor = np.array([[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]], np.float32)
quad = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
block_p, block_i = box((-1.2, 0, -0.5), (-0.2, 1.2, 0.5))
cube_p, cube_i = box((0.4, 0, -0.4), (1.2, 0.8, 0.4))
panel = np.array([[-0.5, 2.5, -0.5], [0.5, 2.5, -0.5], [0.5, 2.5, 0.5], [-0.5, 2.5, 0.5]], np.float32)
scene = vslcuts.load_dict({
    "meshes": [{"positions": floor, "indices": quad, "material": "floor"},
               {"positions": block_p, "indices": block_i, "material": "copper"},
               {"positions": cube_p, "indices": cube_i, "material": "clay"},
               {"positions": panel, "indices": quad, "material": "panel"}],
    "materials": {"floor": {"base_color": (0.6, 0.6, 0.6), "roughness": 0.4},
                  "copper": {"base_color": (0.95, 0.64, 0.54), "metallic": 1.0, "roughness": 0.25},
                  "clay": {"base_color": (0.7, 0.3, 0.2), "ior": 1.0},
                  "panel": {"base_color": (0, 0, 0), "emission": (6.0, 5.0, 4.0)}},
    "lights": [{"type": "spot", "position": (2, 3, 2), "direction": (-1, -1.5, -1), "intensity": 20,
                "outer_cone_degrees": 35}],
    "environment": (0.02, 0.025, 0.03),
})

# A turntable: the camera on a circle, looking at the blocks.
for k, angle in enumerate(np.linspace(0, 2 * math.pi, 2 if tiny else 6, endpoint=False)):
    cam = vslcuts.Camera((4 * math.sin(angle), 2.2, 4 * math.cos(angle)), (0, 0.5, 0), yfov_degrees=40)
    vslcuts.render(scene, "pt", width=size, height=size, spp=4 if tiny else 64, camera=cam, quiet=True).save(
        "turntable_%d.exr" % k)

# Error against time: a path-traced reference, then three gatherers on one light set.
ref = vslcuts.render(scene, "pt", width=size, height=size, time=0.5 if tiny else 30, seed=99, quiet=True).rgb
lights = vslcuts.trace_lights(scene, 500 if tiny else 20_000, "vsl", seed=1)
print("%d VSLs, radii %.3g-%.3g m, %d of depth 1" % (len(lights), lights.radii.min(), lights.radii.max(),
                                                     int((lights.depth == 1).sum())))
fig, ax = plt.subplots(figsize=(5, 3.5))
for method in ("vsl-cuts", "vsl-tree", "vsl-mrcs"):
    points = []
    for spp in ((1, 2) if tiny else (1, 4, 16)):
        r = vslcuts.render(scene, method, width=size, height=size, spp=spp, seed=1, light_set=lights, quiet=True)
        points.append((r.stats["time"]["render"], vslcuts.compare(r.rgb, ref)["relmse"]))
    ax.loglog(*zip(*points), "o-", label=method)
t = [0.1, 0.2] if tiny else [0.5, 2, 8]
ax.loglog(t, [vslcuts.compare(vslcuts.render(scene, "pt", width=size, height=size, time=s, quiet=True).rgb, ref)["relmse"]
              for s in t], "s--", label="pt")
ax.set_xlabel("render seconds")
ax.set_ylabel("relMSE")
ax.legend()
fig.tight_layout()
fig.savefig("error_vs_time.png", dpi=100)
print("wrote turntable_*.exr and error_vs_time.png")
