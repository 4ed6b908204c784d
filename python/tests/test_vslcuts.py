"""The Python module against the library and the CLI (run by ctest as Python.Pytest)."""
import json
import os
import subprocess
import sys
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
    assert keys["cut_error"]["type"] == "real" and keys["cut_error"]["default"] == 0.02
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


@pytest.mark.parametrize("method,cli_opts,py_opts", [
    ("pt", [], {}),
    ("vsl-cuts", ["--lights", "300", "--cut-error", "0.05"], {"lights": 300, "cut_error": 0.05}),
    ("vsl-mrcs", ["--lights", "300", "--clusters", "60", "--rows", "40"], {"lights": 300, "clusters": 60, "rows": 40}),
])
def test_the_same_image_as_the_cli(tmp_path, method, cli_opts, py_opts):
    out = str(tmp_path / "cli.exr")
    subprocess.run([CLI, "render", "builtin:cornell_glossy", "--method", method, "--width", "16", "--height", "16",
                    "--spp", "2", "--seed", "3", "-q", "--no-png", "-o", out] + cli_opts, check=True)
    r = vslcuts.render("builtin:cornell_glossy", method, width=16, height=16, spp=2, seed=3, **py_opts)
    assert np.array_equal(r.rgb, vslcuts.read_exr(out))
    for k, v in py_opts.items():
        assert r.params[k] == v


def test_stats_have_the_keys_of_the_clis_stats(tmp_path):
    # One record (integrator/run_report.h): the same top-level keys and the same memory keys as
    # `render --stats`, with `interrupted` at the top level in both.
    stats = str(tmp_path / "s.json")
    subprocess.run([CLI, "render", "builtin:cornell_box", "--method", "vsl-cuts", "--lights", "200", "--width", "12",
                    "--height", "12", "--spp", "1", "-q", "--no-png", "-o", str(tmp_path / "c.exr"), "--stats", stats],
                   check=True)
    with open(stats) as f:
        cli = json.load(f)
    r = vslcuts.render("builtin:cornell_box", "vsl-cuts", lights=200, width=12, height=12, spp=1, quiet=True)
    assert set(r.stats["memory"]) == set(cli["memory"]) == {"peak_rss", "estimate", "estimate_image",
                                                            "estimate_bytes_per_light"}
    assert r.stats["interrupted"] is False and cli["interrupted"] is False
    assert set(r.stats) == set(cli)


def test_methods_match_render_help():
    # Every method and every method option of methods() is in `vslcuts render --help`.
    out = subprocess.run([CLI, "render", "--help"], capture_output=True, text=True, check=True).stdout
    ms = vslcuts.methods()
    keys = {o["key"] for m in ms for o in m["options"]}
    for m in ms:
        assert "  " + m["name"] + ": " in out, m["name"]
    for k in keys:
        assert "--" + k.replace("_", "-") + " " in out, k
    assert "--cut-error" in out and "cut_error" in keys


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


def test_progress_goes_to_a_callback():
    calls = []
    r = vslcuts.render("builtin:cornell_box", "vsl-cuts", width=16, height=16, spp=8, lights=200,
                       progress=lambda done, total: calls.append((done, total)))
    assert r.rgb.shape == (16, 16, 3)
    assert calls, "the callback was never called"
    assert all(b[0] >= a[0] for a, b in zip(calls, calls[1:])), calls
    assert calls[-1][0] == calls[-1][1] > 0, "the last call is the whole render"

    def fails(done, total):
        raise RuntimeError("stop here")
    with pytest.raises(RuntimeError, match="stop here"):
        vslcuts.render("builtin:cornell_box", "pt", width=8, height=8, spp=4, progress=fails)


def test_two_renders_at_once_give_the_serial_images():
    scene = vslcuts.load_scene("builtin:cornell_glossy")
    args = [dict(method="vsl-cuts", lights=400, seed=3), dict(method="vpl", lights=300, seed=4)]
    serial = [vslcuts.render(scene, width=16, height=16, spp=2, **a).rgb for a in args]
    out = [None, None]

    def run(k):
        out[k] = vslcuts.render(scene, width=16, height=16, spp=2, threads=1, **args[k]).rgb
    ts = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for k in range(2):
        assert np.array_equal(out[k], serial[k]), args[k]


def test_study_takes_the_render_options_as_the_cli_does(tmp_path):
    # max_depth, rr_depth and sampler reach every run, the path tracer's too, as --max-depth,
    # --rr-depth and --sampler do the CLI's.
    ref = str(tmp_path / "ref.exr")
    vslcuts.render("builtin:cornell_box", "pt", width=12, height=12, spp=16, seed=9).save(ref, png=False)
    runs = vslcuts.study("builtin:cornell_box", ref, methods=["pt", "vpl"], pt_times=[0.05], lights=[100], spps=[1],
                         max_depth=1, rr_depth=2, sampler="independent", quiet=True, plot=False)
    subprocess.run([CLI, "study", "builtin:cornell_box", "--reference", ref, "--methods", "pt,vpl", "--pt-times",
                    "0.05", "--lights", "100", "--spp", "1", "--max-depth", "1", "--rr-depth", "2", "--sampler",
                    "independent", "-q", "--out", str(tmp_path / "cli")], check=True, capture_output=True)
    with open(tmp_path / "cli" / "study.json") as f:
        cli = json.load(f)["runs"]
    assert len(runs) == 2 and [r["name"] for r in runs] == [r["name"] for r in cli]
    timed = lambda r: {k: v for k, v in r["params"].items() if not (r["params"].get("time_budget") and k == "spp")}
    for a, b in zip(runs, cli):
        assert (a["params"]["max_depth"], a["params"]["rr_depth"], a["params"]["sampler"]) == (1, 2, "independent")
        assert timed(a) == timed(b), a["name"]


def test_study_runs_the_clis_grid(tmp_path):
    ref = str(tmp_path / "ref.exr")
    vslcuts.render("builtin:cornell_box", "pt", width=16, height=16, spp=64, seed=9).save(ref, png=False)
    grid = dict(methods=["pt", "vsl-cuts"], pt_times=[0.1, 0.2], lights=[200], spps=[1])
    runs = vslcuts.study("builtin:cornell_box", ref, out=str(tmp_path / "py"), cut_error=[0.05, 0.1],
                         stochastic=False, quiet=True, **grid)
    subprocess.run([CLI, "study", "builtin:cornell_box", "--reference", ref, "--methods", "pt,vsl-cuts",
                    "--pt-times", "0.1,0.2", "--lights", "200", "--spp", "1", "--cut-error", "0.05,0.1",
                    "--stochastic", "false", "-q", "--out", str(tmp_path / "cli")], check=True, capture_output=True)
    with open(tmp_path / "cli" / "study.json") as f:
        cli = json.load(f)["runs"]
    assert [r["name"] for r in runs] == [r["name"] for r in cli]
    assert len(runs) == 4 and {r["method"] for r in runs} == {"pt", "vsl-cuts"}
    # The same parameters, but for what a time budget decides (the samples it had time for).
    timed = lambda r: {k: v for k, v in r["params"].items() if not (r["params"].get("time_budget") and k == "spp")}
    for a, b in zip(runs, cli):
        assert timed(a) == timed(b), a["name"]
        assert a["relmse"] > 0 and "stats" in a and "seconds" in a
    cuts = [r for r in runs if r["method"] == "vsl-cuts"]
    assert sorted(r["params"]["cut_error"] for r in cuts) == [0.05, 0.1]
    assert os.path.exists(tmp_path / "py" / "index.html")
    # The Python study's figure is matplotlib's (its PNG says so), the CLI's the renderer's own;
    # both keep the renderer's SVG, and `python3 -m vslcuts.plot` redraws the CLI's.
    software = lambda d: b"Matplotlib" in (tmp_path / d / "relmse_vs_time.png").read_bytes()[:200]
    assert software("py") and not software("cli")
    assert os.path.exists(tmp_path / "py" / "relmse_vs_time.svg")
    subprocess.run([sys.executable, "-m", "vslcuts.plot", str(tmp_path / "cli")], check=True, capture_output=True)
    assert software("cli")
    from vslcuts import plot
    names = [c[0] for c in plot.curves(cli)]
    assert names[0] == "pt" and sorted(names) == sorted({r["curve"] for r in cli})
    # Without out= nothing is kept; bad keywords as for render().
    again = vslcuts.study("builtin:cornell_box", ref, methods=["pt"], pt_times=[0.1], quiet=True)
    assert len(again) == 1 and again[0]["method"] == "pt"
    with pytest.raises(TypeError, match="cut_error"):
        vslcuts.study("builtin:cornell_box", ref, methods=["pt"], cut_eror=0.1)
    with pytest.raises(ValueError, match="not swept"):
        vslcuts.study("builtin:cornell_box", ref, methods=["vsl-cuts"], max_cut=[100, 200])
    with pytest.raises(FileNotFoundError):
        vslcuts.study("builtin:cornell_box", str(tmp_path / "missing.exr"), methods=["pt"])


def test_a_run_that_cannot_fit_is_a_memory_error():
    # 10^9 lights need hundreds of GB by the CLI's estimate: refused before anything is allocated;
    # and a small run refused under a limit of 1 MB.
    with pytest.raises(MemoryError, match="--lights"):
        vslcuts.render("builtin:cornell_box", "vsl-cuts", width=8, height=8, spp=1, lights=1_000_000_000)
    with pytest.raises(MemoryError, match="max_memory"):
        vslcuts.render("builtin:cornell_box", "vsl-cuts", width=64, height=64, spp=1, lights=20_000, max_memory=1e6)


def test_two_renders_are_in_the_renderer_at_once():
    # Without timing: each render's progress callback sees the other render started and not yet
    # finished (one thread each, 1.5 s of path tracing; calls come every 0.2 s).
    scene = vslcuts.load_scene("builtin:cornell_box")
    started, finished, saw_other = [False, False], [False, False], [False, False]

    def run(k):
        def progress(done, total):
            started[k] = True
            if started[1 - k] and not finished[1 - k]:
                saw_other[k] = True
        vslcuts.render(scene, "pt", width=32, height=32, time=1.5, threads=1, progress=progress)
        finished[k] = True
    ts = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert saw_other == [True, True]


def test_arrays_are_not_copies():
    r = vslcuts.render("builtin:cornell_box", "pt", width=16, height=16, spp=1, aovs=True)
    # The renderer's buffer, owned through the array's base, not a fresh NumPy allocation.
    assert not r.rgb.flags.owndata and r.rgb.base is not None
    assert all(not a.flags.owndata for a in r.aovs.values())


def test_compare_is_the_clis(tmp_path):
    a = vslcuts.render("builtin:cornell_box", "pt", width=16, height=16, spp=4, seed=1)
    b = vslcuts.render("builtin:cornell_box", "pt", width=16, height=16, spp=64, seed=2)
    pa, pb = str(tmp_path / "a.exr"), str(tmp_path / "b.exr")
    a.save(pa, png=False)
    b.save(pb, png=False)
    cli = json.loads(subprocess.run([CLI, "compare", "--json", pa, pb], capture_output=True, text=True,
                                    check=True).stdout)
    py = vslcuts.compare(a.rgb, b.rgb)
    for k, v in py.items():
        assert k in cli, (k, cli)
        assert v == pytest.approx(cli[k], rel=1e-6), k


def test_the_stub_lists_the_registry_keywords():
    stub = os.path.join(os.path.dirname(vslcuts.__file__), "__init__.pyi")
    with open(stub) as f:
        text = f.read()
    for m in vslcuts.methods():
        for o in m["options"]:
            assert o["key"] + ":" in text, o["key"]
    assert "cut_error" in vslcuts.render.__doc__ and "Method options" in vslcuts.study.__doc__


@pytest.mark.parametrize("example", ["quick_start.py", "light_sweep.py", "study_plot.py", "arrays_and_cameras.py"])
def test_the_examples_run_headless(example, tmp_path):
    pytest.importorskip("matplotlib")
    path = os.path.join(os.path.dirname(__file__), "..", "examples", example)
    env = dict(os.environ, VSLCUTS_EXAMPLE_TINY="1", MPLBACKEND="Agg")
    subprocess.run([sys.executable, path], cwd=str(tmp_path), env=env, check=True, capture_output=True, timeout=300)
    assert any(n.endswith(".png") for n in os.listdir(tmp_path))


def test_scene_options_are_the_clis(tmp_path):
    # An environment map, the light sampler, the texture limit: the same image as the CLI's flags.
    env = np.zeros((8, 16, 3), dtype=np.float32)
    env[:4] = (0.5, 0.6, 0.9)  # a blue upper half
    envp = str(tmp_path / "env.exr")
    vslcuts.write_exr(envp, env)
    out = str(tmp_path / "cli.exr")
    subprocess.run([CLI, "render", "builtin:cornell_glossy", "--method", "pt", "--width", "12", "--height", "12",
                    "--spp", "2", "--seed", "1", "--env", envp, "--env-scale", "2", "--env-rotate", "30", "--light-sampler", "tree",
                    "-q", "--no-png", "-o", out], check=True, capture_output=True)
    scene = vslcuts.load_scene("builtin:cornell_glossy", env=envp, env_scale=2, env_rotate=30, light_sampler="tree")
    assert scene.info["lights"]["environment"]
    r = vslcuts.render(scene, "pt", width=12, height=12, spp=2, seed=1)
    assert np.array_equal(r.rgb, vslcuts.read_exr(out))
    assert r.stats["light_sampler"]["kind"] == "tree"
    with pytest.raises(FileNotFoundError):
        vslcuts.load_scene("builtin:cornell_box", env=str(tmp_path / "none.exr"))
    with pytest.raises(ValueError, match="light_sampler"):
        vslcuts.load_scene("builtin:cornell_box", light_sampler="best")
    with pytest.raises(ValueError, match="env_scale"):
        vslcuts.load_scene("builtin:cornell_box", env_scale=float("nan"))


def test_sampler_and_solid_angle_options_match_the_cli(tmp_path):
    # The CLI's --sampler and --solid-angle-min, as render(sampler=) and load_scene(solid_angle_min=).
    out = str(tmp_path / "cli.exr")
    subprocess.run([CLI, "render", "builtin:wall_washer", "--method", "pt", "--width", "12", "--height", "12",
                    "--spp", "2", "--seed", "1", "--sampler", "independent", "--solid-angle-min", "0", "-q", "--no-png",
                    "-o", out], check=True, capture_output=True)
    scene = vslcuts.load_scene("builtin:wall_washer", solid_angle_min=0)
    r = vslcuts.render(scene, "pt", width=12, height=12, spp=2, seed=1, sampler="independent")
    assert np.array_equal(r.rgb, vslcuts.read_exr(out))
    assert r.params["sampler"] == "independent"
    default = vslcuts.render(scene, "pt", width=12, height=12, spp=2, seed=1)
    assert default.params["sampler"] == "sobol"
    assert not np.array_equal(default.rgb, r.rgb)
    with pytest.raises(ValueError, match="sampler"):
        vslcuts.render(scene, "pt", width=4, height=4, spp=1, sampler="halton")
    with pytest.raises(ValueError, match="solid_angle_min"):
        vslcuts.load_scene("builtin:wall_washer", solid_angle_min=-1)


def _cli_peak_rss(tmp_path, size):
    # The CLI's peak RSS, from a fresh parent whose only child it is (ru_maxrss is a high-water mark).
    code = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL, "
            "stderr=subprocess.DEVNULL); print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    args = [CLI, "render", "builtin:cornell_box", "--method", "pt", "--width", str(size), "--height", str(size),
            "--spp", "1", "-q", "-o", str(tmp_path / ("rss%d.exr" % size))]
    return 1024 * int(subprocess.run([sys.executable, "-c", code] + args, capture_output=True, text=True,
                                     check=True).stdout)


def test_a_large_render_costs_what_the_clis_costs(tmp_path):
    # No copy: a 2048x2048 render raises the Python process's peak RSS (measured in it with
    # resource, a fresh process so that the high-water mark starts low) by about what it raises the
    # CLI's. The bound is 1.2x the image's bytes above the CLI's; the renderer's own
    # buffers outlive the hand-over, so a copy made by the binding would add a whole image
    # (1.0x), and the bound tested is 0.5x so that such a copy fails. (Measured: 0.03x.)
    image_bytes = 2048 * 2048 * 3 * 4
    cli = _cli_peak_rss(tmp_path, 2048) - _cli_peak_rss(tmp_path, 16)
    code = """
import resource, vslcuts
s = vslcuts.load_scene('builtin:cornell_box')
vslcuts.render(s, 'pt', width=16, height=16, spp=1, quiet=True)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
r = vslcuts.render(s, 'pt', width=2048, height=2048, spp=1, quiet=True)
assert r.rgb.shape == (2048, 2048, 3)
print(1024 * (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before))
"""
    py = int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert cli > image_bytes  # the CLI's render itself holds at least the image
    assert py - cli <= 0.5 * image_bytes, (py, cli, image_bytes)
