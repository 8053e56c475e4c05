"""The cardiac elastodynamics benchmark of Arostica et al. 2025 (problem 1, the
monoventricle) for verify.py: scenes/elastodynamics_step1.yaml at three resolutions (10, 5 and
4 mm: 2, 3 and 4 particle layers across the 10 mm wall), the displacement of the probes p0
and p1 and the cavity volume over time, with each run's wall time and its own accuracy metrics (J's range,
the energy balance). No reference curve of the paper is stored here: the curves are compared
with each other (self-convergence), and the paper's figures are the reference to hold them
against.
"""
import csv
import os

import numpy as np

SCENE = "scenes/elastodynamics_step1.yaml"


def read_series(out):
    with open(os.path.join(out, "series.csv")) as f:
        rows = list(csv.reader(f))
    head = rows[0]
    data = np.array([[float(v) for v in r] for r in rows[1:] if r])
    return {h: data[:, k] for k, h in enumerate(head)}


def displacement(series, probe):
    u = [series["%s.x.%s" % (probe, c)] - series["%s.x.%s" % (probe, c)][0] for c in "xyz"]
    return np.array(u)


def study(R, quick, figdir, plt, table):
    resolutions = ["10mm", "5mm", "4mm"] if not quick else ["10mm"]
    sets_extra = ["time.end=50ms"] if quick else []
    runs = []
    for res in resolutions:
        s = R.run(SCENE, ["geometry.resolution=" + res] + sets_extra, keep=True)
        s["series"] = read_series(s["out"])
        R.drop(s)
        runs.append((res, s))
    finest = runs[-1][1]["series"]
    rows = []
    for res, s in runs:
        m, ser = s["metrics"], s["series"]
        u0, u1 = displacement(ser, "p0"), displacement(ser, "p1")
        vol = ser["lv.volume"] * 1e6
        # the difference to the finest run, over the common output times
        t = ser["time"]
        diff = []
        for probe in ("p0", "p1"):
            uf = displacement(finest, probe)
            ui = displacement(ser, probe)
            d = [np.interp(t, finest["time"], uf[c]) - ui[c] for c in range(3)]
            diff.append(np.max(np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)) * 1e3)
        dv = np.max(np.abs(np.interp(t, finest["time"], finest["lv.volume"] * 1e6) - vol))
        rows.append([res, s["particles"], s["steps"], "%.0f" % s["wall_seconds"],
                     "%.3f" % (np.max(np.linalg.norm(u0, axis=0)) * 1e3),
                     "%.3f" % (np.max(np.linalg.norm(u1, axis=0)) * 1e3),
                     "%.2f" % vol[0], "%.2f" % vol.min(), "%.2f" % vol.max(),
                     "%.3f / %.3f / %.2f" % (diff[0], diff[1], dv),
                     "%.4f-%.4f" % (m["mech.j_min"], m["mech.j_max"]),
                     "%.1e" % m["mech.energy.mismatch"], "`%s`" % s["command"]])
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    for res, s in runs:
        ser = s["series"]
        t = ser["time"]
        for k, probe in enumerate(("p0", "p1")):
            u = displacement(ser, probe) * 1e3
            for c, style in zip(range(3), ("-", "--", ":")):
                ax[k].plot(t, u[c], style, label="%s %s" % (res, "xyz"[c]))
        ax[2].plot(t, ser["lv.volume"] * 1e6, label=res)
    for k, probe in enumerate(("p0", "p1")):
        ax[k].set_title("displacement of %s (mm)" % probe)
        ax[k].set_xlabel("t (s)")
        ax[k].legend(fontsize=6, ncol=3)
    ax[2].set_title("cavity volume lv.volume (mL)")
    ax[2].set_xlabel("t (s)")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "elastodynamics_step1.png"), dpi=110)
    plt.close(fig)
    L = ["# Mechanics: the cardiac elastodynamics benchmark", "",
         "Arostica et al. 2025 (Comput. Methods Appl. Mech. Engrg. 435, 117485), problem 1, the "
         "monoventricle, step 1 (active stress and endocardial pressure), 0 to 1 s: "
         "`%s` (it documents the geometry, material, drivers and boundary conditions). "
         "The resolution gives the particle layers across the 10 mm wall: 2, 3 and 4. "
         "Displacements are of the probes p0 (25, 30, 0) mm and p1 (0, 30, 0) mm, the "
         "particles nearest to those points; `difference to the finest` is the largest, over "
         "time, distance of each curve from the finest run's (p0, p1 in mm, the volume in mL). "
         "No reference curve of the paper is stored in this repository: compare the figure "
         "with the paper's." % SCENE, ""]
    L.append(table(["resolution", "particles", "steps", "wall (s)", "max |u| p0 (mm)",
                    "max |u| p1 (mm)", "V at rest (mL)", "V min (mL)", "V max (mL)",
                    "difference to the finest (p0 / p1 / V)", "J range", "energy mismatch",
                    "command"], rows))
    L += ["", "![Elastodynamics step 1](verification/elastodynamics_step1.png)", ""]
    return "\n".join(L) + "\n"
