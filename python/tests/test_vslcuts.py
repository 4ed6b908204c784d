"""The Python module against the library and the CLI (run by ctest as Python.Pytest)."""
import json
import os
import subprocess
import threading
import warnings

import numpy as np
import pytest

import vslcuts

CLI = os.environ.get("VSLCUTS_CLI", "build/cli/vslcuts")


def test_methods_are_the_registry():
    ms = vslcuts.methods()
    names = [m["name"] for m in ms]
    assert "pt" in names and "vsl-cuts" in names and "vsl-tree" in names
    cuts = next(m for m in ms if m["name"] == "vsl-cuts")
    keys = {o["key"]: o for o in cuts["options"]}
    assert keys["cut_error"]["type"] == "real" and keys["cut_error"]["default"] == "0.02"
    assert "lights" in keys and "vsl_k" in keys and "rows" not in keys
    cli = json.loads(subprocess.run([CLI, "info", "--methods"], capture_output=True, text=True, check=True).stdout)
    assert cli == ms


def test_render_gives_an_array_and_the_run_record():
    scene = vslcuts.load_scene("builtin:cornell_box")
    assert scene.info["triangles"] > 0 and scene.info["lights"]["emissive_triangles"] > 0
    r = vslcuts.render(scene, "pt", width=16, height=12, spp=4)
    assert r.rgb.shape == (12, 16, 3) and r.rgb.dtype == np.float32
    assert np.isfinite(r.rgb).all() and r.rgb.mean() > 0
    assert r.params["method"] == "pt" and r.params["spp"] == 4
    assert "time" in r.stats and "counters" in r.stats


def test_the_same_image_as_the_cli(tmp_path):
    out = str(tmp_path / "cli.exr")
    subprocess.run([CLI, "render", "builtin:cornell_glossy", "--method", "vsl-cuts", "--width", "16", "--height", "16",
                    "--spp", "2", "--lights", "300", "--cut-error", "0.05", "--seed", "3", "-q", "--no-png", "-o", out],
                   check=True)
    r = vslcuts.render("builtin:cornell_glossy", "vsl-cuts", width=16, height=16, spp=2, lights=300, cut_error=0.05,
                       seed=3)
    assert np.array_equal(r.rgb, vslcuts.read_exr(out))
    assert r.params["cut_error"] == 0.05 and r.params["lights"] == 300


def test_option_errors_and_warnings():
    scene = vslcuts.load_scene("builtin:cornell_box")
    with pytest.raises(TypeError, match="cut_error"):
        vslcuts.render(scene, "vsl-cuts", width=4, height=4, spp=1, cut_eror=0.1)
    with pytest.raises(ValueError, match="--cut-error"):
        vslcuts.render(scene, "vsl-cuts", width=4, height=4, spp=1, cut_error=float("nan"))
    with pytest.raises(ValueError, match="--max-cut"):
        vslcuts.render(scene, "vsl-cuts", width=4, height=4, spp=1, max_cut=1.5)
    with pytest.raises(ValueError, match="unknown method"):
        vslcuts.render(scene, "no-such-method", width=4, height=4, spp=1)
    with pytest.warns(UserWarning, match="rows has no effect with method vsl-cuts"):
        vslcuts.render(scene, "vsl-cuts", width=4, height=4, spp=1, lights=50, rows=10)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        vslcuts.render(scene, "vsl-mrcs", width=4, height=4, spp=1, lights=50, rows=10)


def test_scene_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        vslcuts.load_scene(str(tmp_path / "missing.gltf"))
    bad = tmp_path / "bad.gltf"
    bad.write_text('{"asset": {"version": "2.0"}, "buffers": [{"uri": "nothing.bin", "byteLength": 12}]')
    with pytest.raises(vslcuts.SceneError, match="bad.gltf") as e:
        vslcuts.load_scene(str(bad))
    assert isinstance(e.value, ValueError)


def test_exr_round_trip_and_compare(tmp_path):
    a = np.random.default_rng(1).random((5, 7, 3), dtype=np.float32)
    p = str(tmp_path / "a.exr")
    vslcuts.write_exr(p, a)
    b = vslcuts.read_exr(p)
    assert np.array_equal(a, b)
    m = vslcuts.compare(p, a)
    assert m["relmse"] == 0 and m["mean_luminance_ratio"] == pytest.approx(1.0)
    m = vslcuts.compare(a * 2, a)
    assert m["mean_luminance_ratio"] == pytest.approx(2.0, rel=1e-6)


def test_the_gil_is_released_while_rendering():
    # While a render runs in another thread, this one keeps running Python: with the GIL held for
    # the whole render it could not count at all until the render ended.
    scene = vslcuts.load_scene("builtin:glossy_room")
    done = threading.Event()
    t = threading.Thread(target=lambda: (vslcuts.render(scene, "vsl", width=24, height=24, spp=2, lights=2000),
                                         done.set()))
    count = 0
    t.start()
    while not done.is_set() and t.is_alive():
        count += 1
    t.join()
    assert count > 1000


def test_ctrl_c_stops_a_render():
    # SIGINT during a 60 s render: KeyboardInterrupt, long before the budget is spent (the bound
    # is generous: it tells a stopped render from one that ran its course).
    import signal
    import time
    scene = vslcuts.load_scene("builtin:cornell_box")
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        vslcuts.render(scene, "pt", width=32, height=32, time=60)
    assert time.monotonic() - t0 < 30
    # And the next render is not interrupted.
    r = vslcuts.render(scene, "pt", width=8, height=8, spp=1)
    assert r.rgb.shape == (8, 8, 3)
