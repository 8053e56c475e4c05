#!/usr/bin/python3
"""Pictures of a beating-heart run, from its output folder (series.csv, run.h5):

  pv_loop.png      pressure-volume loop of every cavity, one colour per beat
  curves.png       cavity, arterial and atrial pressures (mmHg) and volumes (mL) over time,
                   and the probes' EP potential and active stress where the run has them
  snapshots.png    a mid-plane slice of the particles at end-diastole and end-systole,
                   coloured by the fibre strain and, where the run has it, the activation time
  shape.json       wall thickening and long-axis shortening from end-diastole to end-systole

usage: tools/plot_beat.py OUT_DIR
Needs Debian's python3-matplotlib, python3-numpy and python3-h5py (make run installs them).
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MMHG = 133.322
ML = 1e-6


def read_series(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head, body = rows[0], np.array(rows[1:], dtype=float)
    return {name: body[:, k] for k, name in enumerate(head)}


def cavities(series):
    """Every name with a volume and a pressure; a circulation's chamber that only mirrors a 3D
    cavity of the scene (the closed loop's circulation.lv for the cavity lv) is left out."""
    names = [c[: -len(".volume")] for c in series
             if c.endswith(".volume") and c[: -len(".volume")] + ".pressure" in series]
    return [c for c in names
            if not any(d != c and np.array_equal(series[d + ".volume"], series[c + ".volume"])
                       and np.array_equal(series[d + ".pressure"], series[c + ".pressure"])
                       and "." not in d for d in names)]


def pv_loop(series, out):
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for cav in cavities(series):
        V, p = series[cav + ".volume"] / ML, series[cav + ".pressure"] / MMHG
        beat = series.get(cav + ".beat", np.zeros_like(V))
        for b in np.unique(beat):
            m = beat == b
            ax.plot(V[m], p[m], label="%s, beat %d" % (cav, b))
    ax.set_xlabel("volume (mL)")
    ax.set_ylabel("pressure (mmHg)")
    ax.set_title("pressure-volume loop")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def curves(series, out):
    t = series["time"]
    probes = [n for n in series if n.endswith(".ep_v") or n.endswith(".sigma_1D")]
    rows = 3 if probes else 2
    fig, axes = plt.subplots(rows, 1, figsize=(7, 3 * rows), sharex=True)
    a1, a2 = axes[0], axes[1]
    for name, col in series.items():
        if name.endswith(".pressure") or name.endswith(".p_ar") or name.endswith(".p_at"):
            a1.plot(t, col / MMHG, label=name)
        if name.endswith(".volume") and name[: -len(".volume")] + ".pressure" in series:
            a2.plot(t, col / ML, label=name)
    a1.set_ylabel("pressure (mmHg)")
    a2.set_ylabel("volume (mL)")
    if probes:  # the probes' potential (solid) and active stress (dashed, over its peak)
        a3 = axes[2]
        for name in probes:
            col = series[name]
            if name.endswith(".ep_v"):
                a3.plot(t, col, label=name)
            elif np.max(np.abs(col)) > 0:
                a3.plot(t, col / np.max(np.abs(col)), "--", label=name + " / max")
        a3.set_ylabel("probes")
    axes[-1].set_xlabel("time (s)")
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def snapshots(outdir, series, out):
    import h5py

    path = os.path.join(outdir, "run.h5")
    if not os.path.exists(path):
        return False
    with h5py.File(path, "r") as f:
        if "steps" not in f:
            return False
        steps = [(g.attrs["time"], g) for g in (f["steps"][k] for k in sorted(f["steps"]))]
        if not steps or "x" not in steps[0][1]:
            return False
        cav = cavities(series)
        times = np.array([s[0] for s in steps])
        picks = []
        if cav:  # end-diastole and end-systole of the last beat with both
            k_ed, k_es = ed_es(series, cav[0])
            t = series["time"]
            picks = [("end-diastole", t[k_ed]), ("end-systole", t[k_es])]
        else:
            picks = [("last", times[-1])]
        fields = [n for n in ("e_fibre", "activation_time") if n in steps[-1][1]]
        if not fields:
            return False
        fig, axes = plt.subplots(len(fields), len(picks), figsize=(4.5 * len(picks),
                                 4.2 * len(fields)), squeeze=False)
        for c, (label, tp) in enumerate(picks):
            g = steps[int(np.argmin(abs(times - tp)))][1]
            x = g["x"][:]
            slab = np.abs(x[:, 1]) < 0.5 * np.ptp(x[:, 1]) / 8
            for r, name in enumerate(fields):
                val = g[name][:]
                ax = axes[r][c]
                sc = ax.scatter(x[slab, 0] * 1e3, x[slab, 2] * 1e3, c=val[slab], s=12,
                                cmap="viridis")
                fig.colorbar(sc, ax=ax, label=name + (" (s)" if name == "activation_time" else ""))
                ax.set_title("%s at t = %.3f s" % (label, g.attrs["time"]), fontsize=9)
                ax.set_xlabel("x (mm)")
                ax.set_ylabel("z (mm)")
                ax.set_aspect("equal")
        fig.tight_layout()
        fig.savefig(out, dpi=110)
        plt.close(fig)
    return True


def ed_es(series, cav):
    """The series' indices of end-diastole and end-systole in the last 0.8 s: the inflow
    valve's first closing (phase 0 -> 1) and the outflow valve's last closing after it (2 -> 3;
    the last, as a valve may flicker shut and open again mid-ejection) when
    the series has the cavity's phase, else the largest volume and the smallest. The volume
    alone cannot date end-systole: it stays at its smallest through the isovolumetric
    relaxation, while the wall relaxes."""
    t, V = series["time"], series[cav + ".volume"]
    last = t > t[-1] - min(t[-1], 0.8)
    k_es = int(np.argmin(np.where(last, V, np.inf)))
    k_ed = int(np.argmax(np.where(last & (t <= t[k_es]), V, -np.inf)))
    phase = series.get(cav + ".phase")
    if phase is not None:
        step = last[1:]
        shut = np.flatnonzero(step & (phase[1:] == 1) & (phase[:-1] == 0)) + 1
        ends = np.flatnonzero(step & (phase[1:] == 3) & (phase[:-1] == 2)) + 1
        if len(shut):
            ends = ends[ends > shut[0]]
            if len(ends):
                k_ed, k_es = int(shut[0]), int(ends[-1])
            elif t[shut[0]] <= t[k_es]:
                k_ed = int(shut[0])
    return k_ed, k_es


def shape(outdir, series):
    """Wall thickening and long-axis shortening from end-diastole to end-systole (ed_es) of the
    last beat (the thesis' Table 7.2), at the nearest output steps, when the run has x and the
    sets endo, epi
    and base: the wall's thickness is the mean distance from the long axis (z) of the
    epicardial particles minus that of the endocardial ones, in slabs 10% of the long axis
    thick at 80% (basal), 50% (mid) and 25% (apical) of the reference height above the apex;
    the long axis runs from the base's mean z to the lowest epicardial particle."""
    import h5py

    path = os.path.join(outdir, "run.h5")
    cav = cavities(series)
    if not cav or not os.path.exists(path):
        return None
    with h5py.File(path, "r") as f:
        need = ["static/set_endo", "static/set_epi", "static/set_base"]
        if "steps" not in f or any(n not in f for n in need):
            return None
        endo, epi, base = (f[n][:].astype(bool) for n in need)
        steps = [f["steps"][k] for k in sorted(f["steps"])]
        if "x" not in steps[0]:
            return None
        times = np.array([g.attrs["time"] for g in steps])
        t = series["time"]
        k_ed, k_es = ed_es(series, cav[0])
        X = steps[0]["x"][:] if times[0] == 0 else None
        if X is None:
            return None
        z_apex, z_base = X[epi, 2].min(), X[base, 2].mean()
        levels = {"basal": 0.8, "mid": 0.5, "apical": 0.25}  # height above the apex
        slabs = {k: np.abs(X[:, 2] - (z_apex + h * (z_base - z_apex))) < 0.05 * (z_base - z_apex)
                 for k, h in levels.items()}

        def measure(tp):
            g = steps[int(np.argmin(abs(times - tp)))]
            x = g["x"][:]
            r = np.hypot(x[:, 0], x[:, 1])
            thick = {k: r[m & epi].mean() - r[m & endo].mean() for k, m in slabs.items()}
            length = x[base, 2].mean() - x[epi, 2].min()
            return thick, length, g.attrs["time"]

        th_ed, len_ed, t_ed = measure(t[k_ed])
        th_es, len_es, t_es = measure(t[k_es])
    out = {"t_ed": t_ed, "t_es": t_es, "long_axis_ed_mm": len_ed * 1e3,
           "long_axis_es_mm": len_es * 1e3, "long_axis_shortening": 1 - len_es / len_ed}
    for k in levels:
        out["wall_%s_ed_mm" % k] = th_ed[k] * 1e3
        out["wall_%s_es_mm" % k] = th_es[k] * 1e3
        out["wall_%s_thickening" % k] = th_es[k] / th_ed[k] - 1
    import json

    with open(os.path.join(outdir, "shape.json"), "w") as f:
        json.dump(out, f, indent=1)
    return out


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    outdir = sys.argv[1]
    path = os.path.join(outdir, "series.csv")
    if not os.path.exists(path):
        sys.exit("plot_beat: %s has no series.csv (set output.series_every in the scene)" % outdir)
    series = read_series(path)
    made = []
    if cavities(series):
        pv_loop(series, os.path.join(outdir, "pv_loop.png"))
        made.append("pv_loop.png")
    curves(series, os.path.join(outdir, "curves.png"))
    made.append("curves.png")
    if snapshots(outdir, series, os.path.join(outdir, "snapshots.png")):
        made.append("snapshots.png")
    sh = shape(outdir, series)
    if sh:
        made.append("shape.json")
        walls = ", ".join("%s %.1f -> %.1f mm" % (k, sh["wall_%s_ed_mm" % k], sh["wall_%s_es_mm" % k])
                          for k in ("basal", "mid", "apical"))
        print("plot_beat: end-diastole %.3f s, end-systole %.3f s; wall %s; long axis %.1f -> "
              "%.1f mm (shortening %.1f%%)" % (sh["t_ed"], sh["t_es"], walls, sh["long_axis_ed_mm"],
                                                sh["long_axis_es_mm"],
                                                100 * sh["long_axis_shortening"]))
    print("plot_beat: wrote %s in %s" % (", ".join(made), outdir))


if __name__ == "__main__":
    main()
