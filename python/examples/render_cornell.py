"""Renders the glossy Cornell box with VSL cuts and with the path tracer and compares them.

    PYTHONPATH=build/python python3 python/examples/render_cornell.py
"""
import vslcuts

scene = vslcuts.load_scene("builtin:cornell_glossy")
print(scene, scene.info["lights"])
cuts = vslcuts.render(scene, "vsl-cuts", width=128, height=128, lights=20_000, spp=4)
ref = vslcuts.render(scene, "pt", width=128, height=128, time=10)
cuts.save("cornell_vsl_cuts.exr")
ref.save("cornell_pt.exr")
print("vsl-cuts: %.2f s, pt: %.2f s" % (cuts.stats["time"]["render"], ref.stats["time"]["render"]))
print("vsl-cuts against the path tracer:", vslcuts.compare(cuts.rgb, ref.rgb))
