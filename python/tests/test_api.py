"""The Python API's contract (issue #42): installing with pip, checked arguments, paths and NumPy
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
