#!/usr/bin/env python3
"""Every registered method against its own brute force and the path tracer, on every scene of
data/ (the stiff ones too) and on any glTF files given. Methods come from the
registry (`vslcuts info --methods`), so a new method is checked without touching this file.

For each scene, at SIZE^2 (long side), with --lights lights:
1. Two path-traced references A and B (--ref-spp each, other seeds). A is the reference; its mean
   is known to sigma_A = |mean A - mean B| / sqrt 2, and its floor, its own relMSE, is
   relMSE(B vs A) / 2.
2. exact: each gatherer other than brute force, at zero error (cuts: --cut-error 0, no cap and
   no dark-pixel floor; MRCS: a cluster per light, --clusters above the light count, which
   exceeds --lights by the last path's lights) and --direct sample, against the brute force
   of its light kind on the same lights (same seed). Float summation order aside they are the
   same sum: |mean ratio - 1| <= 1e-4 and relMSE <= 1e-6. Samplers without such a setting
   (`exact_setting` false in `info --methods`: tree sampling) are checked in 4 instead.
3. light sets: the brute force of each kind on --seeds independent light sets, at its defaults,
   and unclamped VPLs emitting their whole BSDF (--clamp-mode none --diffuse-emission false),
   which are unbiased for the light set. Their mean over
   the seeds is known to sigma_M = the seeds' standard deviation / sqrt(seeds).
   - unbiased: unclamped VPL brute force against A: |mean ratio - 1| <= t sigma + 1e-3, where
     sigma combines sigma_M and sigma_A (relative) and t is Student's 99.9% two-sided quantile
     for seeds - 1 degrees of freedom (a false alarm one check in a thousand).
   - blur / clamp: VSL brute force and clamped VPL brute force against the unclamped VPLs on the
     same lights: the method's own bias, within its envelope (below).
4. defaults: every method at its defaults on the same light sets, against its brute force
   (same seed): the gatherer's own error, and against A: the mean ratio, relMSE and the share of
   cuts that stopped at --max-cut. A sampler (no exact setting) is unbiased for its light set:
   its ratio to brute force is 1 within t sigma + 1e-3 over the seeds.

Envelopes (docs/cross_check.md): the gatherers at defaults within 5% of their brute force on the
mean (cuts: each cut's error bound is 2% of its pixel's estimate, plus the capped cuts and the
difference of sampled and cut direct light; MRCS: its clustering); the VSL blur within 5% of
the unclamped VPLs (VSLs move light from sharp highlights to their neighbourhood, which the mean
keeps but a sphere near a surface's edge or horizon can lose or add); clamped VPLs at most the
unclamped mean (a clamp and the diffuse-only emission of one light set only remove light), and
above 1/4 of it. Per-scene envelopes where a
scene documents a larger bias (bench/cross_check_envelopes.json). Every tolerance adds the
check's own noise (t sigma).

Prints one table; exits 1 when any check leaves its envelope.

    python3 bench/cross_check.py                         # every data/ scene, 32^2, 10^4 lights
    python3 bench/cross_check.py --size 128 --lights 100000 --ref-spp 4096 lamp.glb helmet.glb
    python3 bench/cross_check.py --tiny                  # what CI runs: 16^2, 1,000 lights
    python3 bench/cross_check.py --skip-brute --lights 100000 --iterations 8 FILES   # progressive defaults
    python3 bench/cross_check.py --skip-brute --paired ...   # against the path tracer on the same camera samples
"""
import argparse
import concurrent.futures
import glob
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# Student's t, 99.9% two-sided, by degrees of freedom (1..10), then the normal's 3.29.
T999 = [636.6, 31.6, 12.92, 8.61, 6.87, 5.96, 5.41, 5.04, 4.78, 4.59]


def t999(dof):
    return T999[dof - 1] if 1 <= dof <= len(T999) else 3.29


class Runner:
    def __init__(self, cli, out, size, threads, reuse):
        self.cli, self.out, self.size, self.threads, self.reuse = cli, out, size, threads, reuse
        self.methods = json.loads(self.run([cli, "info", "--methods"]))
        self.options = {m["name"]: {o["name"] for o in m["options"]} for m in self.methods}

    @staticmethod
    def run(cmd):
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0:
            raise RuntimeError("failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), r.stdout[-2000:]))
        return r.stdout

    def render(self, scene, tag, method, spp, seed, opts, extra=()):
        """Renders (or with --reuse reuses) one image; options the method does not use are left out,
        `extra` (render options such as --iterations) is passed as it is."""
        name = "%s-%s" % (tag, seed)
        exr, st = os.path.join(self.out, name + ".exr"), os.path.join(self.out, name + ".json")
        if not (self.reuse and os.path.exists(exr) and os.path.exists(st)):
            cmd = [self.cli, "render", scene, "--method", method, "--width", str(self.size), "--height",
                   str(self.size), "--spp", str(spp), "--seed", str(seed), "--threads", str(self.threads),
                   "-q", "--no-png", "-o", exr, "--stats", st]
            for k, v in opts.items():
                if k in self.options[method]:
                    cmd += [k, str(v)]
            self.run(cmd + list(extra))
        with open(st) as f:
            return exr, json.load(f)

    def compare(self, test, ref):
        return json.loads(self.run([self.cli, "compare", test, ref, "--json"]))


def mean_sd(xs):
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return m, float("inf")
    return m, math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


def load_envelopes():
    path = os.path.join(HERE, "cross_check_envelopes.json")
    with open(path) as f:
        return json.load(f)


def envelope(envs, scene, check, method, default):
    key = os.path.splitext(os.path.basename(scene.replace("builtin:", "")))[0]
    return envs.get(key, {}).get(check, {}).get(method, default)


def check_scene(r, scene, a, envs, pool):
    """All checks of one scene; returns table rows (dicts)."""
    tag = os.path.splitext(os.path.basename(scene.replace("builtin:", "")))[0]
    sd = os.path.join(r.out, tag)
    os.makedirs(sd, exist_ok=True)
    rr = Runner.__new__(Runner)
    rr.__dict__.update(r.__dict__)
    rr.out = sd
    L = {"--lights": a.lights}
    # Progressive defaults: --iterations light sets of --lights each, --spp samples each.
    P = ["--iterations", str(a.iterations)] if a.iterations > 1 else []
    seeds = list(range(1, a.seeds + 1))

    jobs = {}

    def submit(key, *args):
        jobs[key] = pool.submit(rr.render, scene, *args)

    submit("refA", "pt-A", "pt", a.ref_spp, 1001, {})
    submit("refB", "pt-B", "pt", a.ref_spp, 1002, {})
    many = [m for m in r.methods if m["kind"]]
    brute = {m["kind"]: m["name"] for m in many if m["gatherer"] == "brute"}
    if a.skip_brute:  # defaults against the path tracer only (brute force at 10^5 lights is hours)
        many = [m for m in many if m["gatherer"] != "brute"]
        if a.paired:  # the path tracer on each seed's camera samples (pt --spp = iterations x spp)
            for s in seeds:
                submit(("pair", s), "pt-pair", "pt", a.spp * max(1, a.iterations), s, {})
    zero = {"--cut-error": 0, "--max-cut": 16777216, "--cut-floor": 0, "--clusters": 1 << 30,
            "--direct": "sample", **L}
    for m in many:
        n = m["name"]
        # `auto` mixes the path tracer and two estimators per tile: no brute force of its own, so
        # only its mean against the path tracer is reported.
        if m["gatherer"] != "brute" and m["exact_setting"] and not a.skip_brute and not m.get("automatic"):
            submit(("exact", n), n + "-exact", n, a.spp, 1, zero)
        for s in seeds:
            submit(("default", n, s), n + "-default", n, a.spp, s, L, P)
    for k, b in ({} if a.skip_brute else brute).items():
        submit(("exact", b), b + "-exact", b, a.spp, 1, zero)
        if k == "vpl":
            for s in seeds:
                submit(("none", s), b + "-none", b, a.spp, s,
                       {"--clamp-mode": "none", "--diffuse-emission": "false", **L}, P)
    done = {k: f.result() for k, f in jobs.items()}

    cmp = lambda t, ref: rr.compare(done[t][0], done[ref][0])
    mean = lambda k: done[k][1]["mean_luminance"]
    ma, mb = mean("refA"), mean("refB")
    sig_a = abs(ma - mb) / math.sqrt(2) / ma  # relative
    floor = cmp("refB", "refA")["relmse"] / 2
    rows = []

    def row(method, check, value, lo, hi, noise, extra=""):
        ok = lo - noise <= value <= hi + noise
        rows.append({"scene": tag, "method": method, "check": check, "value": value, "lo": lo, "hi": hi,
                     "noise": noise, "ok": ok, "extra": extra})

    if a.skip_brute:
        for m in many:
            n = m["name"]
            mm, sm = mean_sd([mean(("default", n, s)) for s in seeds])
            c0 = cmp(("default", n, 1), "refA")
            capped = done[("default", n, 1)][1].get("cut", {}).get("capped_percent")
            est = [("mean vs pt", mm / ma, sm / ma)]
            if a.paired:
                # Paired: the method and the path tracer see the same camera samples for a seed (the
                # emission a camera ray meets is the same number in both), so their difference per
                # seed has no part of that noise, but it has all of the path tracer's at --spp; the
                # ratio is 1 + mean difference / reference. Both are printed: the one with the
                # smaller spread is the better estimate for the scene.
                md, sd = mean_sd([mean(("default", n, s)) - mean(("pair", s)) for s in seeds])
                est.append(("paired vs pt", 1 + md / ma, sd / ma))
            for check, value, spread in est:
                rows.append({"scene": tag, "method": n, "check": check, "value": value, "lo": 0,
                             "hi": float("inf"), "noise": 0.0, "ok": True,
                             "extra": "relMSE %.3g, seeds' sd %.3g%s" % (c0["relmse"], spread, "" if capped is None else
                                                                        ", capped %.0f%%" % capped)})
        return rows
    # exact
    for m in many:
        n = m["name"]
        if m["gatherer"] == "brute" or not m["exact_setting"] or m.get("automatic"):
            continue
        c = cmp(("exact", n), ("exact", brute[m["kind"]]))
        row(n, "exact mean", c["mean_luminance_ratio"], 1 - 1e-4, 1 + 1e-4, 0.0,
            "relMSE %.2g" % c["relmse"])
        rows.append({"scene": tag, "method": n, "check": "exact relMSE", "value": c["relmse"], "lo": 0,
                     "hi": 1e-6, "noise": 0.0, "ok": c["relmse"] <= 1e-6, "extra": ""})
    # light sets
    dof = len(seeds) - 1
    none = [mean(("none", s)) for s in seeds]
    mn, sn = mean_sd(none)
    rel_n = sn / math.sqrt(len(seeds)) / mn
    t = t999(dof)
    row("vpl unclamped", "unbiased vs pt", mn / ma, 1, 1, t * math.hypot(rel_n, sig_a) + 1e-3,
        "floor %.2g" % floor)
    for k, b in brute.items():
        ratios = [mean(("default", b, s)) / mean(("none", s)) for s in seeds]
        mr, sr = mean_sd(ratios)
        name = "blur" if k == "vsl" else "clamp"
        lo, hi = envelope(envs, scene, name, b, [0.95, 1.05] if k == "vsl" else [0.25, 1.0])
        row(b, name + " vs vpl none", mr, lo, hi, t * sr / math.sqrt(len(seeds)))
    # defaults
    for m in many:
        n = m["name"]
        means = [mean(("default", n, s)) for s in seeds]
        mm, sm = mean_sd(means)
        rel_m = sm / math.sqrt(len(seeds)) / mm
        c0 = cmp(("default", n, 1), "refA")
        st = done[("default", n, 1)][1]
        capped = st.get("cut", {}).get("capped_percent")
        extra = "relMSE %.3g%s" % (c0["relmse"], "" if capped is None else ", capped %.0f%%" % capped)
        row(n, "mean vs pt", mm / ma, 0, float("inf"), 0.0, extra)  # reported; the envelopes are below
        if m["gatherer"] != "brute" and not m.get("automatic"):
            ratios = [mean(("default", n, s)) / mean(("default", brute[m["kind"]], s)) for s in seeds]
            mr, sr = mean_sd(ratios)
            lo, hi = envelope(envs, scene, "gatherer", n, [0.95, 1.05])
            row(n, "defaults vs brute", mr, lo, hi, t * sr / math.sqrt(len(seeds)))
            if not m["exact_setting"]:  # a sampler: unbiased for the light set, so 1 within its noise
                lo, hi = envelope(envs, scene, "sampler", n, [1, 1])
                row(n, "unbiased vs brute", mr, lo, hi, t * sr / math.sqrt(len(seeds)) + 1e-3)
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("scenes", nargs="*", help="glTF files or builtin:NAME (default: every scene of data/)")
    p.add_argument("--vslcuts", default=os.path.join(ROOT, "build", "cli", "vslcuts"))
    p.add_argument("--out", default=os.path.join(ROOT, "build", "cross_check"))
    p.add_argument("--size", type=int, default=32)
    p.add_argument("--lights", type=int, default=10000)
    p.add_argument("--spp", type=int, default=2)
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--ref-spp", type=int, default=8192)
    p.add_argument("--iterations", type=int, default=1,
                   help="the defaults (and the unclamped VPLs) as progressive renders of this many light sets, "
                        "--spp samples each; the exact checks stay one light set")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="renders at once (each on one thread)")
    p.add_argument("--tiny", action="store_true", help="CI: 16^2, 1,000 lights, 2 spp, 6 seeds, 2048 spp references")
    p.add_argument("--json", help="write the rows here")
    p.add_argument("--reuse", action="store_true", help="reuse the images of an earlier run in --out")
    p.add_argument("--skip-brute", action="store_true",
                   help="only the methods other than brute force, at their defaults, against the path tracer")
    p.add_argument("--paired", action="store_true",
                   help="with --skip-brute: also each seed's mean difference to the path tracer on the same camera "
                        "samples (the visible emission's noise cancels, the path tracer's own adds)")
    a = p.parse_args()
    if a.paired and not a.skip_brute:
        p.error("--paired needs --skip-brute")
    if a.tiny:
        a.size, a.lights, a.spp, a.seeds, a.ref_spp = 16, 1000, 2, 6, 2048
    scenes = a.scenes or sorted(glob.glob(os.path.join(ROOT, "data", "*.gltf")) +
                                glob.glob(os.path.join(ROOT, "data", "stiff", "*.gltf")))
    os.makedirs(a.out, exist_ok=True)
    r = Runner(a.vslcuts, a.out, a.size, 1 if a.jobs > 1 else 0, a.reuse)
    envs = load_envelopes()
    rows = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        for sc in scenes:
            try:
                rows += check_scene(r, sc, a, envs, pool)
            except RuntimeError as e:
                rows.append({"scene": sc, "method": "-", "check": "render", "value": float("nan"), "lo": 0,
                             "hi": 0, "noise": 0, "ok": False, "extra": str(e).splitlines()[0]})
    print("%-16s %-22s %-20s %10s  %-22s %s" % ("scene", "method", "check", "value", "envelope", ""))
    for w in rows:
        env = "" if w["hi"] == float("inf") else "[%.4g, %.4g] +- %.2g" % (w["lo"], w["hi"], w["noise"])
        print("%-16s %-22s %-20s %10.5g  %-22s %s%s" % (w["scene"][:16], w["method"], w["check"], w["value"], env,
                                                         w["extra"], "" if w["ok"] else "   <-- FAIL"))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    bad = [w for w in rows if not w["ok"]]
    print("cross_check: %d checks, %d outside their envelope" % (len(rows), len(bad)))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
