"""The Python API's contract: installing with pip, checked arguments, paths and NumPy
types, cancellation with the partial image. Run by ctest as Python.Pytest."""
import json
import os
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import vslcuts

CLI = os.environ.get("VSLCUTS_CLI", "build/cli/vslcuts")
ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_pip_installs_into_a_venv_and_imports_from_another_folder(tmp_path):
    # pip builds through CMake (setup.py) in the build tree this test runs from, which is then
    # only brought up to date; the venv sees Debian's numpy (--system-site-packages). Nothing is
    # downloaded: --no-build-isolation --no-index.
    build = pathlib.Path(CLI).resolve().parents[1]
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    py = str(venv / "bin" / "python")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["VSLCUTS_BUILD_DIR"] = str(build)
    r = subprocess.run([py, "-m", "pip", "install", "--no-build-isolation", "--no-index", "--no-deps", "-q",
                        str(ROOT)], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    code = ("import vslcuts, os; r = vslcuts.render('cornell_box', 'pt', width=8, height=8, spp=2, quiet=True);"
            "print(vslcuts.__version__, r.rgb.shape, os.path.dirname(vslcuts.__file__))")
    r = subprocess.run([py, "-c", code], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    version, _, where = r.stdout.strip().partition(" ")
    assert version == vslcuts.__version__
    assert "(8, 8, 3)" in where and str(venv) in where, r.stdout  # the venv's copy, not the build tree's
    assert (pathlib.Path(where.split()[-1]) / "__init__.pyi").exists(), "the type stub is installed"
    r = subprocess.run([py, "-m", "pip", "uninstall", "-y", "-q", "vslcuts"], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([py, "-c", "import vslcuts"], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode != 0 and "No module named 'vslcuts'" in r.stderr


@pytest.mark.parametrize("kw, error, text", [
    (dict(spp=-1), ValueError, "spp must be in [0, 16777216], got -1 (0: the method's default)"),
    (dict(spp=1.5), TypeError, "spp must be an integer, not float"),
    (dict(spp=True), TypeError, "spp must be an integer, not bool"),
    (dict(time=-1), ValueError, "time must be a finite number in [0, 1e+07], got -1.0"),
    (dict(time=float("nan")), ValueError, "time must be a finite number"),
    (dict(time="2"), TypeError, "time must be a number, not str"),
    (dict(iterations=-1), ValueError, "iterations must be in [0, 1048576], got -1"),
    (dict(width=-5), ValueError, "width must be in [0, 32768], got -5"),
    (dict(height=1 << 20), ValueError, "height must be in [0, 32768]"),
    (dict(threads=-1), ValueError, "threads must be in [0, 4096], got -1 (0: all cores)"),
    (dict(seed=-1), ValueError, "seed must be at least 0, got -1"),
    (dict(seed=2 ** 64), ValueError, "seed must be at least 0"),
    (dict(radius_alpha=1.5), ValueError, "radius_alpha must be a finite number in [0.001, 0.999]"),
    (dict(max_depth=-2), ValueError, "max_depth must be in [-1,"),
    (dict(rr_depth=0), ValueError, "rr_depth must be in [1, 1048576], got 0"),
    (dict(max_memory=-1), ValueError, "max_memory must be a finite number"),
    (dict(sampler="halton"), ValueError, "sampler must be 'sobol' or 'independent', got 'halton'"),
    (dict(progress=3), TypeError, "progress must be callable"),
    (dict(cancel=True), TypeError, "cancel must be a threading.Event"),
])
def test_refused_arguments_name_themselves(kw, error, text):
    with pytest.raises(error) as e:
        vslcuts.render("builtin:cornell_box", "pt", **{"width": 8, "height": 8, "spp": 1, **kw})
    assert text in str(e.value) and str(e.value).startswith("render(): "), str(e.value)


def test_the_seed_range_is_the_whole_uint64():
    r = vslcuts.render("builtin:cornell_box", "pt", width=4, height=4, spp=1, seed=2 ** 64 - 1, quiet=True)
    assert r.params["seed"] == 2 ** 64 - 1


def test_path_like_and_numpy_types(tmp_path):
    scene = vslcuts.load_scene(ROOT / "data" / "cornell_box.gltf")
    a = vslcuts.render(scene, "vsl-cuts", width=np.int32(8), height=np.int64(8), spp=np.uint8(2), time=np.float32(0),
                       lights=np.int64(100), stochastic=np.bool_(True), cut_error=np.float64(0.05), quiet=True)
    b = vslcuts.render(scene, "vsl-cuts", width=8, height=8, spp=2, lights=100, stochastic=True, cut_error=0.05,
                       quiet=True)
    assert np.array_equal(a.rgb, b.rgb)
    out = tmp_path / "a.exr"
    a.save(out)
    assert out.exists() and (tmp_path / "a.png").exists()
    assert np.array_equal(vslcuts.read_exr(out), a.rgb)
    assert vslcuts.compare(out, out)["relmse"] == 0
    with pytest.raises(TypeError, match="save\\(\\): path must be a path"):
        a.save(3)


def test_builtin_scenes_by_their_listed_names():
    for name in vslcuts.builtin_scenes():
        assert vslcuts.load_scene(name).info["name"] == vslcuts.load_scene("builtin:" + name).info["name"]
    with pytest.raises(FileNotFoundError, match="built-in scenes: .*cornell_box"):
        vslcuts.load_scene("cornel_box")


def test_png_for_notebooks():
    r = vslcuts.render("builtin:cornell_box", "pt", width=8, height=4, spp=1, quiet=True)
    png = r._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert int.from_bytes(png[16:20], "big") == 8 and int.from_bytes(png[20:24], "big") == 4


def test_max_depth_is_the_clis(tmp_path):
    out = tmp_path / "cli.exr"
    subprocess.run([CLI, "render", "builtin:cornell_box", "--method", "pt", "--width", "8", "--height", "8",
                    "--spp", "4", "--max-depth", "2", "--rr-depth", "1", "-q", "--no-png", "-o", str(out)], check=True)
    r = vslcuts.render("builtin:cornell_box", "pt", width=8, height=8, spp=4, max_depth=2, rr_depth=1, quiet=True)
    assert np.array_equal(vslcuts.read_exr(out), r.rgb)
    assert r.params["max_depth"] == 2


def _long_render(**kw):
    return vslcuts.render("builtin:cornell_box", "pt", width=32, height=32, time=60, quiet=True, **kw)


def test_cancel_from_another_thread_returns_the_partial_image():
    cancel = threading.Event()
    threading.Timer(0.5, cancel.set).start()
    t0 = time.monotonic()
    r = _long_render(cancel=cancel)
    assert time.monotonic() - t0 < 30  # a stopped render, not one that ran its 60 s
    assert r.stats["interrupted"] is True and r.params["interrupted"] is True
    assert r.params["spp"] >= 1 and np.isfinite(r.rgb).all() and r.rgb.mean() > 0
    # The flag is the render's: the next one runs to its end.
    r = vslcuts.render("builtin:cornell_box", "pt", width=8, height=8, spp=2, quiet=True, cancel=threading.Event())
    assert r.stats["interrupted"] is False and r.params["spp"] == 2


def test_a_render_in_a_worker_thread_can_be_cancelled():
    cancel, result = threading.Event(), {}
    worker = threading.Thread(target=lambda: result.setdefault("r", _long_render(cancel=cancel)))
    worker.start()
    time.sleep(0.5)
    cancel.set()
    worker.join(30)
    assert not worker.is_alive() and result["r"].stats["interrupted"] is True


def test_a_progress_callback_that_returns_false_or_raises_stops_the_render():
    t0 = time.monotonic()
    r = _long_render(progress=lambda done, total: time.monotonic() - t0 < 0.5)
    assert r.stats["interrupted"] is True and time.monotonic() - t0 < 30

    def fails(done, total):
        if time.monotonic() - t0 > 0.5:
            raise RuntimeError("stop here")
    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="stop here"):
        _long_render(progress=fails)
    assert time.monotonic() - t0 < 30


def test_method_option_defaults_are_typed():
    kinds = {"integer": int, "real": float, "boolean": bool, "flag": bool, "choice": str}
    seen = 0
    for m in vslcuts.methods():
        for o in m["options"]:
            assert type(o["default"]) is kinds[o["type"]], (m["name"], o)
            seen += 1
    assert seen > 20
    cuts = {o["key"]: o["default"] for m in vslcuts.methods() if m["name"] == "vsl-cuts" for o in m["options"]}
    assert cuts["lights"] == 10000 and cuts["stochastic"] is False and cuts["cut_error"] == 0.02


def test_study_takes_an_array_reference_and_warns_of_an_unused_size(tmp_path):
    ref = vslcuts.render("builtin:cornell_box", "pt", width=8, height=8, spp=64, quiet=True).rgb
    runs = vslcuts.study("builtin:cornell_box", ref, methods=["pt"], pt_times=[0.05], quiet=True, plot=False)
    assert len(runs) == 1 and runs[0]["relmse"] > 0
    # The fields the docstring names (those of every run).
    for key in ("name", "method", "curve", "seconds", "params", "relmse", "rmse", "mare", "ssim",
                "mean_luminance_ratio", "warnings", "stats", "progressive"):
        assert key in runs[0] and key in vslcuts.study.__doc__, key
    vslcuts.write_exr(tmp_path / "ref.exr", ref)
    with pytest.warns(UserWarning, match="width and height size a reference made here"):
        vslcuts.study("builtin:cornell_box", tmp_path / "ref.exr", methods=["pt"], pt_times=[0.05], width=16,
                      quiet=True, plot=False)


def test_the_record_round_trip(tmp_path):
    # Render.save writes what the CLI writes (layers and the parameters header), and
    # Render.load / read_exr(layers=True) read both back, from either writer.
    r = vslcuts.render("builtin:cornell_box", "pt", width=8, height=6, spp=2, aovs=True, quiet=True)
    r.save(tmp_path / "py.exr", png=False)
    back = vslcuts.Render.load(tmp_path / "py.exr")
    assert np.array_equal(back.rgb, r.rgb) and back.params == r.params
    assert sorted(back.aovs) == sorted(r.aovs) and all(np.array_equal(back.aovs[k], r.aovs[k]) for k in r.aovs)
    cli = tmp_path / "cli.exr"
    subprocess.run([CLI, "render", "builtin:cornell_box", "--method", "pt", "--width", "8", "--height", "6", "--spp",
                    "2", "--aovs", "-q", "--no-png", "-o", str(cli)], check=True)
    rgb, aovs, attributes = vslcuts.read_exr(cli, layers=True)
    assert np.array_equal(rgb, r.rgb)
    assert sorted(aovs) == sorted(r.aovs) and all(np.array_equal(aovs[k], r.aovs[k]) for k in r.aovs)
    assert json.loads(attributes["vslcuts/params"])["method"] == "pt"
    assert vslcuts.Render.load(cli).params["spp"] == 2


def test_compare_refuses_what_the_cli_refuses():
    a = np.ones((4, 6, 3), np.float32)
    with pytest.raises(ValueError, match="the test is 6x4x3 but the reference is 5x4x3"):
        vslcuts.compare(a, np.ones((4, 5, 3), np.float32))
    bad = a.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="1 NaN/Inf pixels in the reference"):
        vslcuts.compare(a, bad)
    assert vslcuts.compare(bad, a)["test_non_finite_pixels"] == 1


def test_the_camera_override(tmp_path):
    scene = vslcuts.load_scene("cornell_box")
    base = vslcuts.render(scene, "pt", width=12, height=12, spp=2, quiet=True)
    # The scene's own camera, given back: the same image bit for bit.
    same = vslcuts.render(scene, "pt", width=12, height=12, spp=2, quiet=True, camera=vslcuts.Camera.of_scene(scene))
    assert np.array_equal(same.rgb, base.rgb)
    # Another camera: the image of a glTF whose camera node holds the same matrix, from the CLI.
    cam = vslcuts.Camera((0.1, 0.35, -0.6), (0.35, 0.2, 0.4), yfov_degrees=50)
    moved = vslcuts.render(scene, "pt", width=12, height=12, spp=2, quiet=True, camera=cam)
    assert not np.array_equal(moved.rgb, base.rgb)
    assert moved.params["camera"]["yfov_degrees"] == pytest.approx(50)
    with open(ROOT / "data" / "cornell_box.gltf") as f:
        doc = json.load(f)
    cols, yfov, _ = cam._native()
    node = next(n for n in doc["nodes"] if "camera" in n)
    for k in ("translation", "rotation", "scale"):
        node.pop(k, None)
    node["matrix"] = cols
    doc["cameras"][node["camera"]]["perspective"]["yfov"] = yfov
    (tmp_path / "moved.gltf").write_text(json.dumps(doc))
    out = tmp_path / "moved.exr"
    subprocess.run([CLI, "render", str(tmp_path / "moved.gltf"), "--method", "pt", "--width", "12", "--height", "12",
                    "--spp", "2", "-q", "--no-png", "-o", str(out)], check=True)
    assert np.array_equal(vslcuts.read_exr(out), moved.rgb)
    # The scene's camera is back for the next render.
    assert np.array_equal(vslcuts.render(scene, "pt", width=12, height=12, spp=2, quiet=True).rgb, base.rgb)
    with pytest.raises(TypeError, match="camera must be a vslcuts.Camera"):
        vslcuts.render(scene, "pt", width=4, height=4, spp=1, camera=(0, 0, 0))
    with pytest.raises(ValueError, match="up must not be parallel"):
        vslcuts.Camera((0, 0, 0), (0, 1, 0))


def _box_dict():
    # A floor, a back wall and an emitting quad under the ceiling; a point, a spot pointing down
    # and a directional light; a camera; a blue-grey sky.
    quad = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    return {
        "meshes": [
            {"positions": np.array([[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]], np.float32), "indices": quad,
             "material": "floor"},
            {"positions": np.array([[-1, 0, -1], [1, 0, -1], [1, 2, -1], [-1, 2, -1]], np.float32), "indices": quad,
             "material": "metal"},
            {"positions": np.array([[-0.3, 1.9, -0.3], [0.3, 1.9, -0.3], [0.3, 1.9, 0.3], [-0.3, 1.9, 0.3]],
                                   np.float32), "indices": quad, "material": "lamp"},
        ],
        "materials": {"floor": {"base_color": (0.7, 0.6, 0.5), "ior": 1.0},
                      "metal": {"base_color": (0.9, 0.9, 0.9), "metallic": 1.0, "roughness": 0.3},
                      "lamp": {"base_color": (0, 0, 0), "emission": (4.0, 3.5, 3.0)}},
        "lights": [{"type": "point", "position": (0.5, 1.0, 0.5), "intensity": 0.5},
                   {"type": "spot", "position": (-0.5, 1.5, 0.0), "direction": (0, -1, 0), "intensity": 2.0,
                    "inner_cone_degrees": 10, "outer_cone_degrees": 30},
                   {"type": "directional", "direction": (0, -1, 0), "intensity": 0.3, "color": (1, 0.9, 0.8)}],
        "camera": {"position": (0, 1, 3), "target": (0, 0.7, 0), "yfov_degrees": 50},
    }


def _box_gltf(path):
    # The same scene written by hand as glTF: packed buffers, quaternions, the camera's matrix.
    import base64
    import math
    import struct
    d = _box_dict()
    data, views, accessors, meshes, nodes = bytearray(), [], [], [], []
    mats = {"floor": 0, "metal": 1, "lamp": 2}
    for i, m in enumerate(d["meshes"]):
        p = m["positions"]
        pos = struct.pack("<12f", *p.reshape(-1).tolist())
        idx = struct.pack("<6I", 0, 1, 2, 0, 2, 3)
        for raw in (pos, idx):
            views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(raw)})
            data.extend(raw)
        accessors.append({"bufferView": 2 * i, "componentType": 5126, "count": 4, "type": "VEC3",
                          "min": p.min(axis=0).tolist(), "max": p.max(axis=0).tolist()})
        accessors.append({"bufferView": 2 * i + 1, "componentType": 5125, "count": 6, "type": "SCALAR"})
        meshes.append({"primitives": [{"attributes": {"POSITION": 2 * i}, "indices": 2 * i + 1,
                                       "material": mats[m["material"]]}]})
        nodes.append({"mesh": i})
    h = 1 / math.sqrt(2)
    down = [-h, 0.0, 0.0, h]  # -Z onto -Y: a quarter turn about -X
    nodes += [{"translation": [0.5, 1.0, 0.5], "extensions": {"KHR_lights_punctual": {"light": 0}}},
              {"translation": [-0.5, 1.5, 0.0], "rotation": down, "extensions": {"KHR_lights_punctual": {"light": 1}}},
              {"rotation": down, "extensions": {"KHR_lights_punctual": {"light": 2}}}]
    cam = vslcuts.Camera((0, 1, 3), (0, 0.7, 0), yfov_degrees=50)
    cols, yfov, _ = cam._native()
    nodes.append({"camera": 0, "matrix": cols})
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes,
        "meshes": meshes, "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(bytes(data)).decode()}],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.6, 0.5, 1], "metallicFactor": 0, "roughnessFactor": 1},
             "extensions": {"KHR_materials_ior": {"ior": 1.0}}},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1], "metallicFactor": 1,
                                      "roughnessFactor": 0.3}},
            {"pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0, "roughnessFactor": 1},
             "emissiveFactor": [1.0, 3.5 / 4, 3.0 / 4],
             "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": yfov, "znear": 1e-3}}],
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_ior"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "point", "color": [1, 1, 1], "intensity": 0.5},
            {"type": "spot", "color": [1, 1, 1], "intensity": 2.0,
             "spot": {"innerConeAngle": math.radians(10), "outerConeAngle": math.radians(30)}},
            {"type": "directional", "color": [1, 0.9, 0.8], "intensity": 0.3}]}},
    }
    path.write_text(json.dumps(doc))
    return path


def test_load_dict_is_the_same_image_as_the_gltf(tmp_path):
    by_dict = vslcuts.load_dict({**_box_dict(), "environment": (0.1, 0.12, 0.15)})
    by_file = vslcuts.load_scene(_box_gltf(tmp_path / "box.gltf"), env_color=(0.1, 0.12, 0.15))
    for info in (by_dict.info, by_file.info):
        assert info["triangles"] == 6 and info["lights"]["punctual"] == 3 and info["lights"]["emissive_triangles"] == 2
    for method, kw in (("pt", {}), ("vsl-cuts", {"lights": 300})):
        a = vslcuts.render(by_dict, method, width=16, height=12, spp=4, quiet=True, **kw)
        b = vslcuts.render(by_file, method, width=16, height=12, spp=4, quiet=True, **kw)
        assert a.rgb.mean() > 0 and np.array_equal(a.rgb, b.rgb), method
    # The glTF that load_dict wrote renders from the CLI too.
    path = vslcuts.scene_dict.write_gltf(_box_dict(), tmp_path / "written.gltf")
    out = tmp_path / "cli.exr"
    subprocess.run([CLI, "render", path, "--method", "pt", "--width", "16", "--height", "12", "--spp", "4", "-q",
                    "--no-png", "-o", str(out)], check=True)
    c = vslcuts.render(vslcuts.load_dict(_box_dict()), "pt", width=16, height=12, spp=4, quiet=True)
    assert np.array_equal(vslcuts.read_exr(out), c.rgb)


@pytest.mark.parametrize("change, error, text", [
    (lambda d: d.update(lamps=[]), ValueError, "the scene: unknown key 'lamps'"),
    (lambda d: d["meshes"][0].update(colour=1), ValueError, "mesh 0: unknown key 'colour'"),
    (lambda d: d["meshes"][0].update(positions=np.zeros((4, 2))), ValueError, "mesh 0 positions must be an (N, 3)"),
    (lambda d: d["meshes"][0].update(indices=np.array([0, 1, 7])), ValueError, "triangles (a multiple of 3) of vertices 0..3"),
    (lambda d: d["meshes"][0].update(indices=np.array([0.0, 1, 2])), TypeError, "mesh 0 indices must be integers"),
    (lambda d: d["meshes"][0].update(material="gold"), ValueError, "names the material 'gold'"),
    (lambda d: d["materials"]["floor"].update(roughness=2), ValueError, "material 'floor' roughness must be"),
    (lambda d: d["lights"].append({"type": "area"}), ValueError, "type must be point, spot or directional"),
    (lambda d: d["lights"][1].update(inner_cone_degrees=40), ValueError, "inner_cone_degrees 40 exceeds"),
    (lambda d: d.update(camera=3), TypeError, "camera must be a vslcuts.Camera"),
])
def test_load_dict_refuses_a_bad_dict_by_name(change, error, text):
    d = _box_dict()
    change(d)
    with pytest.raises(error) as e:
        vslcuts.load_dict(d)
    assert text in str(e.value), str(e.value)


def test_a_light_set_shared_by_gatherers_gives_their_own_images():
    scene = vslcuts.load_scene("cornell_glossy")
    ls = vslcuts.trace_lights(scene, 400, "vsl", seed=7)
    assert len(ls) > 0 and ls.identity["lights"] == 400 and ls.identity["kind"] == "vsl"
    n = len(ls)
    for name, shape in (("positions", (n, 3)), ("normals", (n, 3)), ("flux", (n, 3)), ("radii", (n,)), ("depth", (n,))):
        a = getattr(ls, name)
        assert a.shape == shape and not a.flags.writeable, name
    assert np.allclose(np.linalg.norm(ls.normals, axis=1), 1, atol=1e-4)
    assert (ls.radii > 0).all() and (ls.depth >= 1).all() and (ls.flux >= 0).all()
    for method, kw in (("vsl-cuts", {}), ("vsl-tree", {}), ("vsl-mrcs", {}), ("vsl", {})):
        own = vslcuts.render(scene, method, width=12, height=12, spp=2, seed=7, lights=400, quiet=True, **kw)
        shared = vslcuts.render(scene, method, width=12, height=12, spp=2, seed=7, light_set=ls, quiet=True, **kw)
        assert np.array_equal(own.rgb, shared.rgb), method
        assert shared.stats["many_light"]["shared_light_set"] is True, method
    # The views stay valid as long as the arrays do, after the set itself is gone.
    pos = ls.positions
    del ls
    assert np.isfinite(pos).all()


def test_a_light_set_refuses_what_it_was_not_traced_for():
    scene = vslcuts.load_scene("cornell_box")
    ls = vslcuts.trace_lights(scene, 100, "vpl")
    with pytest.raises(ValueError, match="the light set was traced as"):
        vslcuts.render(scene, "vsl-cuts", width=4, height=4, spp=1, light_set=ls, quiet=True)
    with pytest.raises(ValueError, match="light_set was traced on another scene"):
        vslcuts.render(vslcuts.load_scene("cornell_box"), "vpl-cuts", width=4, height=4, spp=1, light_set=ls)
    with pytest.raises(ValueError, match="light_set is for a many-light method"):
        vslcuts.render(scene, "pt", width=4, height=4, spp=1, light_set=ls)
    with pytest.raises(ValueError, match="iterations must be 0 or 1"):
        vslcuts.render(scene, "vpl-cuts", width=4, height=4, spp=1, iterations=3, light_set=ls)
    with pytest.raises(TypeError, match="light_set must be a vslcuts.LightSet"):
        vslcuts.render(scene, "vpl-cuts", width=4, height=4, spp=1, light_set=[1, 2])
    with pytest.raises(ValueError, match="kind must be one of 'vpl', 'vsl'"):
        vslcuts.trace_lights(scene, 100, "photons")


@pytest.mark.parametrize("call, error, text", [
    (lambda: vslcuts.load_scene("cornell_box", env_scale=-1), ValueError, "load_scene(): env_scale must be"),
    (lambda: vslcuts.load_scene("cornell_box", env_color=(1, 2)), TypeError, "env_color must be three numbers"),
    (lambda: vslcuts.load_scene("cornell_box", light_sampler="bvh"), ValueError, "light_sampler must be"),
    (lambda: vslcuts.load_scene("cornell_box", default_light=1), TypeError, "default_light must be a bool"),
    (lambda: vslcuts.load_scene("cornell_box", max_texture_pixels=0.5), TypeError, "max_texture_pixels must be an integer"),
    (lambda: vslcuts.load_scene("cornell_box", envmap="x"), TypeError, "unexpected keyword argument 'envmap'"),
    (lambda: vslcuts.load_scene(3), TypeError, "scene must be a path"),
    (lambda: vslcuts.study("cornell_box", "r.exr", width=-1), ValueError, "study(): width must be in [0, 32768]"),
    (lambda: vslcuts.study("cornell_box", "r.exr", pt_times=1.0), TypeError, "pt_times must be a list"),
    (lambda: vslcuts.study("cornell_box", "r.exr", lights=[0]), ValueError, "study(): lights must be in [1, 1099511627776], got 0"),
    (lambda: vslcuts.study("cornell_box", "r.exr", methods=[3]), TypeError, "methods must be names"),
    (lambda: vslcuts.study("cornell_box", "r.exr", max_depth=-2), ValueError, "study(): max_depth must be in [-1,"),
    (lambda: vslcuts.study("cornell_box", "r.exr", rr_depth=0), ValueError, "study(): rr_depth must be in [1,"),
    (lambda: vslcuts.study("cornell_box", "r.exr", sampler="halton"), ValueError, "study(): sampler must be"),
    (lambda: vslcuts.trace_lights("cornell_box", 0), ValueError, "trace_lights(): count must be"),
])
def test_scene_study_and_light_arguments_are_checked(call, error, text):
    with pytest.raises(error) as e:
        call()
    assert text in str(e.value), str(e.value)


def test_on_iteration_sees_each_mean_and_can_stop():
    seen = []
    r = vslcuts.render("builtin:cornell_box", "vpl-cuts", width=8, height=8, spp=1, iterations=3, lights=100,
                       quiet=True, on_iteration=lambda img, info: seen.append((img.copy(), info)))
    assert [i["iteration"] for _, i in seen] == [0, 1, 2] and [i["spp"] for _, i in seen] == [1, 2, 3]
    assert np.array_equal(seen[-1][0], r.rgb), "the last mean is the image"
    r = vslcuts.render("builtin:cornell_box", "vpl-cuts", width=8, height=8, spp=1, iterations=50, lights=100,
                       quiet=True, on_iteration=lambda img, info: info["iteration"] < 1)
    assert r.stats["interrupted"] is True and r.params["spp"] == 2


def test_a_reference_gives_each_iteration_its_error(tmp_path):
    ref = vslcuts.render("builtin:cornell_box", "pt", width=8, height=8, spp=64, quiet=True)
    r = vslcuts.render("builtin:cornell_box", "vpl-cuts", width=8, height=8, spp=1, iterations=2, lights=100,
                       reference=ref.rgb, quiet=True)
    its = r.stats["iterations"]["per_iteration"]
    assert len(its) == 2 and all(i["relmse"] > 0 for i in its), its
    last = vslcuts.compare(r.rgb, ref.rgb)["relmse"]
    assert its[-1]["relmse"] == pytest.approx(last, rel=1e-6)
    with pytest.raises(ValueError, match="the reference is 8x8 but the render is 4x4"):
        vslcuts.render("builtin:cornell_box", "vpl-cuts", width=4, height=4, spp=1, iterations=2, reference=ref.rgb)
