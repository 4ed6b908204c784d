#!/usr/bin/env python3
"""Checks that images are bit for bit what they were (a refactor must not change a pixel): either
two vslcuts binaries against each other, or one binary against recorded pixel hashes.

  scripts/check_identical.py OLD_VSLCUTS NEW_VSLCUTS [--size 24] [--spp 2] [--extra "ARGS"] [--scenes A,B]
  scripts/check_identical.py VSLCUTS --record tests/data/image_hashes.json [--size 24] [--spp 2] [--extra "ARGS"]
  scripts/check_identical.py VSLCUTS --against tests/data/image_hashes.json [--threads 1]

Two binaries: every method on every built-in scene with both (OLD is usually a build of the last
commit: git worktree add /tmp/ref HEAD; cmake ...), each pair compared with `vslcuts compare`.
The renders are small (24x24, 2 spp, 2,000 lights, 1 iteration; `auto` 2 iterations) and run
one at a time; the script prints each pair that differs and exits 1 if any does. --extra adds
options to both runs (e.g. "--sampler independent" where the new binary's default changed).

--record FILE: renders every method on every built-in scene (or --methods, --scenes) with one
binary and writes each render's pixel hash (`vslcuts compare X.exr --hash`: the pixels only, not
the header's times and commit), the settings and the machine's fingerprint to FILE. ctest's
Images.BitIdenticalToTheRecord checks tests/data/image_hashes.json (100 renders, about 35 s on
two cores).

--against FILE: renders the recorded renders with one binary, with the recorded settings, and
prints each one whose hash differs; exit 1 if any does, or if a method or built-in scene of the
binary is not in the record. Images depend on the machine: on the CPU through Embree's choice of
ISA at run time and glibc's libm variants (FMA or not), and on the compiler, the build type, the
Embree and glibc versions. Where the fingerprint of those differs from the recorded one the check
cannot say anything: it prints which field differs and exits 77 (ctest's SKIP_RETURN_CODE),
neither a pass nor a failure. --threads (default 2) does not enter the hashes: an image is the
same for any thread count. --extra or --size with --against replace the recorded values (a
control: the check must then fail).

A change that alters images on purpose re-records, with a Release build of the change, on a
machine like CI's (2-core x86-64 with AVX-512 and FMA, Debian 12's GCC and Embree):

  scripts/check_identical.py build/cli/vslcuts --record tests/data/image_hashes.json

and commits the file with the change, saying in the message why the images changed."""
import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import time

SKIP = 77  # ctest SKIP_RETURN_CODE
# What the CPU decides: Embree picks SSE2, SSE4.2, AVX, AVX2 or AVX-512 kernels by these features
# (its AVX2 needs F16C, FMA, LZCNT, BMI1, BMI2; its AVX-512 F, DQ, CD, BW, VL), and glibc's
# libm picks FMA, FMA4, AVX2 or SSE2 variants of exp, log, pow, sin, cos, tan, atan ... by them.
ISA_FLAGS = ["sse2", "sse4_1", "sse4_2", "popcnt", "avx", "f16c", "fma", "fma4", "abm", "bmi1", "bmi2", "avx2",
             "avx512f", "avx512dq", "avx512cd", "avx512bw", "avx512vl"]
# (LZCNT is "abm" in /proc/cpuinfo, where some virtual machines leave it out while CPUID, which
# Embree reads, has it: this project's machine does. The flags are a proxy for the CPU's answer.)


def render_cmd(binary, scene, method, out, s, threads):
    cmd = [binary, "render", "builtin:" + scene, "--method", method, "-o", out, "--no-png", "-q",
           "--width", str(s["size"]), "--height", str(s["size"]), "--spp", str(s["spp"]), "--seed", "3",
           "--threads", str(threads)]
    if method not in ("pt", "auto"):
        cmd += ["--lights", "2000", "--iterations", "1"]
    if method == "auto":
        cmd += ["--iterations", "2"]
    return cmd + s["extra"].split()


def run(binary, scene, method, out, s, threads=2):
    r = subprocess.run(render_cmd(binary, scene, method, out, s, threads), capture_output=True, text=True)
    return r.returncode == 0, r.stderr.strip()


def identical(binary, a, b):
    """The colour of a and b the same in every pixel: compare's RMSE (a sum of squared float
    differences in double, so any difference is > 0) is exactly 0. The headers may differ (a new
    parameter recorded)."""
    r = subprocess.run([binary, "compare", a, b, "--json"], capture_output=True, text=True)
    return r.returncode == 0 and json.loads(r.stdout)["rmse"] == 0.0


def pixel_hash(binary, exr):
    r = subprocess.run([binary, "compare", exr, "--hash"], capture_output=True, text=True, check=True)
    return r.stdout.split()[0]


def methods(binary):
    r = subprocess.run([binary, "info", "builtin:cornell_box"], capture_output=True, text=True, check=True)
    names, scenes = [], []
    for line in r.stdout.splitlines():
        parts = line.split()
        if line.startswith("  ") and parts and not parts[0].startswith("("):
            names.append(parts[0])
        if line.startswith("built-in"):
            scenes = parts[1:]
    return ["pt"] + names, scenes


def elf_comment(path):
    """The compilers named in the binary's .comment section (GCC: "GCC: (Debian 12.2.0-14) 12.2.0",
    clang: "clang version ..."), distinct, sorted; the static libraries' objects are in it too."""
    try:
        with open(path, "rb") as f:
            data = f.read()
        if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
            return "unknown (not a 64-bit little-endian ELF file)"
        shoff, = struct.unpack_from("<Q", data, 0x28)
        shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3a)
        sections = [struct.unpack_from("<IIQQQQ", data, shoff + i * shentsize) for i in range(shnum)]
        strtab_off = sections[shstrndx][4]
        for name, _, _, _, off, size in sections:
            end = data.index(b"\0", strtab_off + name)
            if data[strtab_off + name:end] == b".comment":
                found = {s.decode("utf-8", "replace") for s in data[off:off + size].split(b"\0") if s}
                return "; ".join(sorted(found))
        return "unknown (no .comment section)"
    except (OSError, ValueError, struct.error, IndexError) as e:
        return "unknown (%s)" % e


def shared_library(binary, stem):
    """The file name the dynamic loader resolves for lib<stem> (its version: libembree3.so.3.13.5)."""
    try:
        out = subprocess.run(["ldd", binary], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError) as e:
        return "unknown (%s)" % e
    for line in out.splitlines():
        parts = line.split()
        if parts and parts[0].startswith("lib" + stem) and "=>" in parts and len(parts) > parts.index("=>") + 1:
            return os.path.basename(os.path.realpath(parts[parts.index("=>") + 1]))
    return "none"


def build_type(binary):
    """CMAKE_BUILD_TYPE from the CMakeCache.txt of the build tree the binary is in (constant
    folding of math calls, which GCC rounds exactly, differs between -O0 and -O2)."""
    d = os.path.dirname(os.path.abspath(binary))
    while True:
        cache = os.path.join(d, "CMakeCache.txt")
        if os.path.exists(cache):
            with open(cache, encoding="utf-8", errors="replace") as f:
                for line in f:
                    if line.startswith("CMAKE_BUILD_TYPE:"):
                        return line.split("=", 1)[1].strip() or "(none)"
            return "(none)"
        if os.path.dirname(d) == d:
            return "unknown (no CMakeCache.txt above the binary)"
        d = os.path.dirname(d)


def fingerprint(binary):
    """What the images depend on besides the code: the CPU's model and ISA features, the
    compiler, the build type, glibc (libm) and Embree."""
    model, flags = "unknown", set()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and model == "unknown":
                    model = value.strip()
                if key.strip() == "flags" and not flags:
                    flags = set(value.split())
    except OSError:
        pass
    try:
        libc = os.confstr("CS_GNU_LIBC_VERSION")
    except (ValueError, OSError, AttributeError):
        libc = "unknown"
    return {
        "cpu_model": model,
        "cpu_isa_flags": " ".join(f for f in ISA_FLAGS if f in flags),
        "compiler": elf_comment(binary),
        "build_type": build_type(binary),
        "libc": libc,
        "embree": shared_library(binary, "embree"),
        "glibc_tunables": os.environ.get("GLIBC_TUNABLES", ""),  # can mask the CPU features glibc uses
    }


def record(args, settings):
    names, scenes = methods(args.binaries[0])
    if args.scenes:
        scenes = args.scenes.split(",")
    if args.methods:
        names = args.methods.split(",")
    renders = []
    t0 = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "a.exr")
        for scene, m in [(s, m) for s in scenes for m in names]:
            ok, err = run(args.binaries[0], scene, m, out, settings, args.threads)
            if not ok:
                print(f"FAILED  {scene} {m}: {err}")
                return 1
            renders.append({"scene": scene, "method": m, "hash": pixel_hash(args.binaries[0], out)})
            print(f"{renders[-1]['hash']}  {scene} {m}", flush=True)
    rec = {
        "about": "Pixel hashes of vslcuts renders (scripts/check_identical.py --record; checked by "
                 "--against, ctest Images.BitIdenticalToTheRecord). Re-record when a change alters images on "
                 "purpose.",
        "fingerprint": fingerprint(args.binaries[0]),
        "settings": settings,
        "renders": renders,
    }
    head = json.dumps({k: v for k, v in rec.items() if k != "renders"}, indent=1)
    with open(args.record, "w", encoding="utf-8") as f:  # a render a line, for readable diffs
        f.write(head[:-2] + ',\n "renders": [\n' + ",\n".join("  " + json.dumps(r) for r in renders) + "\n ]\n}\n")
    print(f"{len(renders)} renders recorded in {args.record} ({time.time() - t0:.0f} s); the fingerprint:")
    for k, v in rec["fingerprint"].items():
        print(f"  {k}: {v}")
    return 0


def against(args, cli_settings):
    binary = args.binaries[0]
    with open(args.against, encoding="utf-8") as f:
        rec = json.load(f)
    here = fingerprint(binary)
    differ = [k for k in sorted(set(here) | set(rec["fingerprint"])) if here.get(k) != rec["fingerprint"].get(k)]
    if differ:
        print(f"SKIPPED: this machine or build is not the one {args.against} was recorded on, so its images may "
              f"differ without a change of the code:")
        for k in differ:
            print(f"  {k}: recorded {rec['fingerprint'].get(k)!r}, here {here.get(k)!r}")
        print("(re-record on this kind of machine with --record to check here)")
        return SKIP
    settings = dict(rec["settings"])
    for k, v in cli_settings.items():
        if v is not None and v != settings.get(k):
            print(f"note: {k} {v!r} instead of the recorded {settings.get(k)!r}: the renders should differ")
            settings[k] = v
    bad, t0 = 0, time.time()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "a.exr")
        for r in rec["renders"]:
            ok, err = run(binary, r["scene"], r["method"], out, settings, args.threads)
            h = pixel_hash(binary, out) if ok else None
            if h != r["hash"]:
                bad += 1
                what = f"recorded {r['hash']}, now {h}" if ok else f"render failed: {err}"
                print(f"DIFFERS {r['scene']} {r['method']}: {what}", flush=True)
            else:
                print(f"same    {r['scene']} {r['method']}", flush=True)
    # Coverage: a method or built-in scene added since the record is checked nowhere.
    names, scenes = methods(binary)
    missing = [f"method {m}" for m in names if m not in {r["method"] for r in rec["renders"]}]
    missing += [f"scene {s}" for s in scenes if s not in {r["scene"] for r in rec["renders"]}]
    for m in missing:
        print(f"NOT RECORDED {m}: re-record with --record (see this script's docstring)")
    not_recorded = f", {len(missing)} not recorded" if missing else ""
    print(f"{bad} of {len(rec['renders'])} renders differ from {args.against}{not_recorded} "
          f"({time.time() - t0:.0f} s, --threads {args.threads})")
    if bad:
        print("If the change alters images on purpose, re-record: scripts/check_identical.py BINARY --record "
              f"{args.against} (and say why in the commit)")
    return 1 if bad or missing else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("binaries", nargs="+", metavar="VSLCUTS", help="OLD NEW, or one binary with --record/--against")
    ap.add_argument("--size", type=int, default=None, help="image width and height (default 24)")
    ap.add_argument("--spp", type=int, default=None, help="samples per pixel (default 2)")
    ap.add_argument("--extra", default=None, help="more render options, e.g. \"--first-bounce trace\"")
    ap.add_argument("--scenes", default="", help="comma-separated built-ins (default: all)")
    ap.add_argument("--methods", default="", help="--record: comma-separated methods (default: all)")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--record", metavar="FILE", help="write one binary's pixel hashes and fingerprint to FILE")
    mode.add_argument("--against", metavar="FILE", help="compare one binary's renders with FILE's hashes")
    ap.add_argument("--threads", type=int, default=2, help="render threads (the images are the same for any)")
    args = ap.parse_args()
    if len(args.binaries) != (1 if args.record or args.against else 2):
        ap.error("give OLD and NEW binaries, or one binary with --record or --against")
    cli_settings = {"size": args.size, "spp": args.spp, "extra": args.extra}
    if args.against:
        if args.scenes or args.methods:
            ap.error("--against renders what the record holds (--scenes and --methods are for --record)")
        return against(args, cli_settings)
    settings = {"size": args.size or 24, "spp": args.spp or 2, "extra": args.extra or ""}
    if args.record:
        return record(args, settings)
    old, new = args.binaries
    names, scenes = methods(new)
    if args.scenes:
        scenes = args.scenes.split(",")
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            for m in names:
                a, b = os.path.join(tmp, "a.exr"), os.path.join(tmp, "b.exr")
                oka, ea = run(old, scene, m, a, settings, args.threads)
                okb, eb = run(new, scene, m, b, settings, args.threads)
                same = oka and okb and identical(new, a, b)
                if not same:
                    bad += 1
                    print(f"DIFFERS {scene} {m}: {ea or ''} {eb or ''}".rstrip(), flush=True)
                else:
                    print(f"same    {scene} {m}", flush=True)
    print(f"{bad} of {len(scenes) * len(names)} renders differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
