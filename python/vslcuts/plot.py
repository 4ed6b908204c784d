"""The study's relMSE-against-time figure drawn with matplotlib.

    python3 -m vslcuts.plot STUDY_DIR [-o figure.png]

redraws a study folder's relmse_vs_time.png (written by `vslcuts study` or vslcuts.study) from its
study.json. vslcuts.study(out=...) calls it itself when matplotlib is installed; the folder's SVG
stays the renderer's own, which needs nothing outside the library.
"""
import argparse
import collections
import json
import os


def _load(study):
    # A folder, a study.json path, a parsed study.json, or its list of runs.
    if isinstance(study, (str, os.PathLike)):
        path = os.fspath(study)
        if os.path.isdir(path):
            path = os.path.join(path, "study.json")
        with open(path) as f:
            study = json.load(f)
    if isinstance(study, dict):
        return study.get("runs", []), study.get("scene", "")
    return list(study), ""


def curves(runs):
    """(label, seconds, relmse, progressive) per curve, as the report's plot groups them: the
    single-set runs of one configuration in time order, and each progressive run's per-iteration
    curve on its own."""
    single = collections.defaultdict(list)
    out = []
    for r in runs:
        if r.get("progressive") and r.get("iteration_curve"):
            t, e = zip(*r["iteration_curve"])
            out.append((r["curve"], list(t), list(e), True))
        else:
            single[r["curve"]].append((r["seconds"], max(r["relmse"], 1e-12)))
    for name, pts in single.items():
        pts.sort()
        out.append((name, [p[0] for p in pts], [p[1] for p in pts], False))
    # The path tracer first, then alphabetical: the legend reads in the same order on every run.
    out.sort(key=lambda c: (c[0] != "pt", c[0]))
    return out


def plot_study(study, path=None, ax=None, title=None):
    """Draws relMSE against wall time for every curve of `study` (a folder, a study.json path, a
    parsed study.json or the runs vslcuts.study returns): the path tracer in black with its 1/t
    extrapolation past its last run, single light sets dashed with markers, progressive runs solid.
    Writes `path` when given; returns the matplotlib Figure."""
    import matplotlib
    if ax is None and path is not None and not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs, scene = _load(study)
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.2, 4.8))
    else:
        fig = ax.figure
    cs = curves(runs)
    others_min = min((min(e) for name, _, e, _ in cs if name != "pt"), default=None)
    for name, t, e, progressive in cs:
        if name == "pt":
            ax.loglog(t, e, "o-", color="black", lw=2, label="path tracer")
            # Its 1/t line out to the lowest error another run reached (the equal-error time).
            k = min(range(len(e)), key=lambda i: e[i])
            if others_min is not None and others_min < e[k]:
                ax.loglog([t[k], t[k] * e[k] / others_min], [e[k], others_min], ":", color="black", lw=1,
                          label="path tracer, 1/t extrapolated")
        elif progressive:
            ax.loglog(t, e, "-", lw=1.6, label=name)
        else:
            ax.loglog(t, e, "s--", ms=4, lw=1, label=name + " (one light set)")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("relMSE")
    ax.set_title(title if title is not None else "relMSE against time" + (": " + scene if scene else ""))
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    if path is not None:
        fig.savefig(os.fspath(path), dpi=100)
        plt.close(fig)
    return fig


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m vslcuts.plot",
                                 description="Redraws a study folder's relmse_vs_time.png with matplotlib.")
    ap.add_argument("study", help="a study folder (with study.json) or a study.json")
    ap.add_argument("-o", "--out", help="the figure to write (default: STUDY/relmse_vs_time.png)")
    a = ap.parse_args(argv)
    folder = a.study if os.path.isdir(a.study) else os.path.dirname(a.study) or "."
    out = a.out or os.path.join(folder, "relmse_vs_time.png")
    plot_study(a.study, out)
    print(out)


if __name__ == "__main__":
    main()
