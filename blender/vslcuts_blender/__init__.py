"""vslcuts as a Blender render engine: F12 (or `blender -b file.blend -E VSLCUTS -f 1`) renders the
evaluated scene with vslcuts, progressively in the render window. The `vslcuts` Python module
must be importable by Blender's Python (Debian's Blender runs /usr/bin/python3's 3.11: set
PYTHONPATH to the build's build/python, or `pip install .`). Settings: Properties > Render."""

bl_info = {
    "name": "vslcuts",
    "author": "the vslcuts developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties > Render > Render Engine",
    "description": "Many-light rendering for glossy global illumination (virtual spherical lights, light cuts)",
    "category": "Render",
}

from . import engine  # noqa: E402  (bpy is importable only inside Blender)


def register():
    engine.register()


def unregister():
    engine.unregister()
