"""The thin-front part of docs/VERIFICATION.md (called by verify.py): issue 10's slab.

The slab of scenes/ep_slab.yaml with a realistic conductivity, d_f = 1e-4 m^2/s and ar = 0.16
(a front about 0.2 mm wide), the corner cube stimulated at 0.5/ms for 2 ms, against tools/ep_grid
(the independent finite-difference solver) with the same parameters, refined until converged.
Compared: P8 - P1 (the far corner's activation after the stimulated corner's) and P9 - P1 (the
centre's), for the default operator (correction tensor, a support of 3 spacings) and the
positive ones (correction positive or entropic, 2 spacings), on the lattice and on a relaxed
random cloud, each against its run time.
"""
import json
import os
import subprocess
import sys

import numpy as np

import verify_ep

SLAB = "scenes/ep_slab.yaml"
D_F, AR = 1e-4, 0.16
STIMULUS = ("[{shape: box, min: [0, 0, 0], max: [1.5 mm, 1.5 mm, 1.5 mm], amplitude: 0.5 1/ms, "
            "duration: 2 ms}]")
END = 0.12
P1 = np.array([0.0, 0.0, 0.0])
P8 = np.array([20e-3, 7e-3, 3e-3])
P9 = np.array([10e-3, 3.5e-3, 1.5e-3])
# (cloud, correction, support in spacings, label). The lattice is geometry/box's vertex fill,
# whose particles sit on P1, P8 and P9; the relaxed random cloud is its blue_noise fill, read at
# those points by MLS (`sample: mls`).
OPERATORS = [("vertex", "tensor", 3, "lattice, the former default: correction tensor, support 3"),
             ("vertex", "positive", 2, "lattice, the scene's default: correction positive, "
              "support 2"),
             ("vertex", "positive", 2.5, "lattice, correction positive, support 2.5"),
             ("blue_noise", "positive", 2, "blue noise, correction positive, support 2"),
             ("blue_noise", "entropic", 2, "blue noise, correction entropic, support 2")]
MLS_PROBES = ["probes.%s={at: [%g mm, %g mm, %g mm], sample: mls}" % (n, *(1e3 * p))
              for n, p in (("p1", P1), ("p8", P8), ("p9", P9))]


def grid_run(build, threads, scratch, dx):
    out = os.path.join(scratch, "thin_grid.npy")
    args = ["--size", "0.02", "0.007", "0.003", "--dx", "%g" % dx, "--end", "%g" % END,
            "--d_f", "%g" % D_F, "--ar", "%g" % AR, "--amplitude", "500", "--duration", "0.002",
            "--stim-min", "0", "0", "0", "--stim-max", "0.0015", "0.0015", "0.0015"]
    shown = " ".join(["build/bin/ep_grid"] + args + ["--threads %d" % threads])
    print("  " + shown, flush=True)
    proc = subprocess.run([os.path.join(build, "bin", "ep_grid"), "--out", out, "--threads",
                           str(threads)] + args, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit("verify: this run failed:\n  %s\n%s" % (shown, proc.stderr.strip()))
    meta = json.loads(proc.stdout)
    t = np.load(out)
    os.remove(out)
    h = np.array(meta["spacing"])
    at = verify_ep.trilinear(t, h, np.array([P1, P8, P9]))
    return {"dx": dx, "p8": 1e3 * (at[1] - at[0]), "p9": 1e3 * (at[2] - at[0]),
            "wall": meta.get("wall_seconds", float("nan")), "command": shown}


def sph_run(R, h_mm, fill, correction, ratio, extra=()):
    sets = list(extra) + ["ep.d_f=%g" % D_F, "ep.ar=%g" % AR, "ep.stimuli=%s" % STIMULUS,
            "time.end=%gms" % (1e3 * END), "geometry.spacing=%gmm" % h_mm,
            "sph.support_radius=%gmm" % (ratio * h_mm), "ep.correction=%s" % correction]
    if fill != "vertex":
        sets += ["geometry.fill=%s" % fill] + MLS_PROBES
    s = R.run(SLAB, sets)
    a = {p: s["probes"][p]["final"].get("activation_time", -1) for p in ("p1", "p8", "p9")}
    ok = all(v is not None and v >= 0 for v in a.values())
    m = s["metrics"]
    return {"h": h_mm, "dt": s["dt"], "setup": m.get("ep.operator_setup_seconds", float("nan")),
            "p8": 1e3 * (a["p8"] - a["p1"]) if ok else float("nan"),
            "p9": 1e3 * (a["p9"] - a["p1"]) if ok else float("nan"),
            "not_activated": int(m.get("ep.not_activated", 0)),
            "infeasible": m.get("ep.operator_infeasible_rows"),
            "wall": s["wall_seconds"], "particles": s["particles"], "command": s["command"],
            "metrics": m}


def feasibility(R, table, quick):
    """Rows without a consistent positive stencil, by cloud, support and anisotropy, on a
    3 mm cube at 0.25 mm with oblique fibres (set-up only: time.end 0): among the neighbours
    (widen 1) and after the interior rows have looked further (widen 2, the default); and the
    whole operator's explicit limit (scheme split, so that imex does not take the stiff pairs
    out of it)."""
    ratios = [2, 3] if quick else [1.5, 2, 2.5, 3]
    ars = [0.16, 1.0] if quick else [0.16, 0.3, 1.0]
    rows = []
    for fill in ("vertex", "random", "blue_noise"):
        for k in ratios:
            cells = []
            for ar in ars:
                sets = ["geometry.size=[3 mm, 3 mm, 3 mm]", "geometry.fill=%s" % fill,
                        "sph.volumes=%s" % ("shepard" if fill == "random" else "geometry"),
                        "fibres.direction=[1, 2, 3]", "sph.support_radius=%gmm" % (0.25 * k),
                        "ep.ar=%g" % ar, "ep.correction=positive", "ep.scheme=split",
                        "time.end=0s"]
                near = R.run("scenes/ep_slab.yaml", sets + ["ep.widen=1"])
                s = R.run("scenes/ep_slab.yaml", sets)
                m = s["metrics"]
                cells.append("%d, %d of %d; %.3g ms" % (
                    near["metrics"]["ep.operator_infeasible_rows"],
                    m["ep.operator_infeasible_rows"], s["particles"],
                    1e3 * m["ep.dt_diffusion_limit"]))
            rows.append([fill, "%g" % k] + cells)
    return table(["cloud", "support (spacings)"] + ["ar %g" % a for a in ars], rows)


def study(R, build, threads, quick, figdir, plt, table):
    scratch = R.scratch
    grids = [0.4e-3, 0.2e-3] if quick else [0.2e-3, 0.1e-3, 0.05e-3]
    spacings = [0.5, 0.4] if quick else [0.25, 0.2, 0.15, 0.125]
    ref = [grid_run(build, threads, scratch, dx) for dx in grids]
    r8, r9 = ref[-1]["p8"], ref[-1]["p9"]
    runs = {(f, c, k): [sph_run(R, h, f, c, k) for h in spacings] for f, c, k, _ in OPERATORS}
    # the step: the scene's operator at 0.15 mm (0.4 mm quick) at cfl 0.5 (the default), 0.25
    # and 0.125
    h_step = 0.4 if quick else 0.15
    steps = [(cfl, sph_run(R, h_step, "vertex", "positive", 2, ["ep.cfl=%g" % cfl]))
             for cfl in (0.5, 0.25, 0.125)]

    out = []
    out.append("# Electrophysiology with thin fronts (issue 10)\n")
    out.append("`%s` with d_f = %g m^2/s and ar = %g (a front about 0.2 mm wide), the corner cube "
               "stimulated at 0.5/ms for 2 ms, until %g ms. The reference is `tools/ep_grid` with "
               "the same parameters, refined to %g mm. The SPH clouds: the vertex lattice, and a "
               "relaxed random (blue-noise) cloud (`geometry.fill=blue_noise`: a random cloud "
               "relaxed by 40 sweeps of a short-range repulsion, smallest particle distance "
               "about 0.8 spacings, Voronoi volumes), read at the points by MLS. P8 - P1 "
               "is the far corner's activation after the stimulated corner's, P9 - P1 the "
               "centre's." % (SLAB, D_F, AR, 1e3 * END, 1e3 * grids[-1]))
    out.append("\n## The reference\n")
    out.append(table(["dx (mm)", "P8 - P1 (ms)", "P9 - P1 (ms)", "command"],
                     [["%g" % (1e3 * g["dx"]), "%.3f" % g["p8"], "%.3f" % g["p9"],
                      "`%s`" % g["command"]] for g in ref]))
    out.append("\nThe finest grid changes P8 - P1 by %.2f%% and P9 - P1 by %.2f%% from the one "
               "before: the reference values are those of the finest.\n" %
               (100 * abs(ref[-1]["p8"] - ref[-2]["p8"]) / r8,
                100 * abs(ref[-1]["p9"] - ref[-2]["p9"]) / r9))
    out.append("## SPH, the former default and the positive operators, on a lattice and a "
               "relaxed random cloud\n")
    rows = []
    for f, c, k, label in OPERATORS:
        for r in runs[(f, c, k)]:
            rows.append([label, "%g" % r["h"], r["particles"], "%.1f" % r["wall"],
                         "%.2f" % r["setup"],
                         "%.2f" % r["p8"], "%+.2f%%" % (100 * (r["p8"] - r8) / r8),
                         "%.2f" % r["p9"], "%+.2f%%" % (100 * (r["p9"] - r9) / r9),
                         r["not_activated"],
                         "-" if r["infeasible"] is None else "%d" % r["infeasible"],
                         "`%s`" % r["command"]])
    out.append(table(["operator", "spacing (mm)", "particles", "wall (s)", "setup (s)",
                      "P8 - P1 (ms)",
                      "error", "P9 - P1 (ms)", "error", "not activated",
                      "rows without a positive stencil", "command"], rows))
    def best(key):
        ok = [r for r in runs[key + (2,)] if r["wall"] <= 20 and not r["not_activated"] and
              abs(r["p8"] - r8) <= 0.02 * r8 and abs(r["p9"] - r9) <= 0.02 * r9]
        return ("**yes**, at %g mm (%.1f s)" % (ok[0]["h"], ok[0]["wall"])) if ok else "**no**"

    r2, r25 = runs[("vertex", "positive", 2)][-1], runs[("vertex", "positive", 2.5)][-1]
    eb = [r for r in runs[("blue_noise", "entropic", 2)] if r["h"] == spacings[-2]][0]

    def err(r, q, ref_):
        return "%+.2f%%" % (100 * (r[q] - ref_) / ref_)

    out.append("\nP8 and P9 within 2%% of the reference in a run of at most 20 s on %d threads: "
               "on the lattice with correction positive, %s; on the blue-noise cloud with "
               "correction entropic, %s (positive: %s). With fibres along a lattice axis, as "
               "here, 2 spacings are the best support; 2.5, which oblique fibres need (the LV "
               "below), costs accuracy at a given spacing here: at %g mm P8 %s and P9 %s, "
               "against %s and %s at 2 spacings. The operator's set-up takes at most %.0f%% "
               "of a run (the blue-noise cloud's entropic rows at %g mm: %.2f of %.1f s).\n" %
               (threads, best(("vertex", "positive")), best(("blue_noise", "entropic")),
                best(("blue_noise", "positive")), r25["h"], err(r25, "p8", r8),
                err(r25, "p9", r9), err(r2, "p8", r8), err(r2, "p9", r9),
                100 * max(r["setup"] / r["wall"] for rs in runs.values() for r in rs),
                eb["h"], eb["setup"], eb["wall"]))
    out.append("## The time step\n")
    out.append("The scene's operator (lattice, correction positive, support 2) at %g mm with "
               "the step at `ep.cfl` times the diffusion limit; the default is 0.5. The "
               "difference to cfl 0.125 is the default step's error; the scheme is first "
               "order in the step (forward Euler for diffusion, the reaction sub-stepped).\n"
               % h_step)
    srows = []
    for cfl, r in steps:
        srows.append(["%g" % cfl, "%.3g" % (1e3 * r["dt"]), "%.1f" % r["wall"],
                      "%.2f" % r["p8"], "%+.2f%%" % (100 * (r["p8"] - steps[-1][1]["p8"]) /
                                                     steps[-1][1]["p8"]),
                      "%.2f" % r["p9"], "%+.2f%%" % (100 * (r["p9"] - steps[-1][1]["p9"]) /
                                                     steps[-1][1]["p9"]),
                      "`%s`" % r["command"]])
    out.append(table(["cfl", "step (ms)", "wall (s)", "P8 - P1 (ms)", "against cfl 0.125",
                      "P9 - P1 (ms)", "against cfl 0.125", "command"], srows))
    out.append("")
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for f, c, k, label in OPERATORS:
        rs = runs[(f, c, k)]
        w = [r["wall"] for r in rs]
        ax.loglog(w, [abs(r["p8"] - r8) / r8 for r in rs], "o-", label=label + ", P8")
        ax.loglog(w, [max(abs(r["p9"] - r9) / r9, 1e-5) for r in rs], "s--", label=label + ", P9")
    ax.axhline(0.02, color="gray", lw=0.8)
    ax.set_xlabel("wall time (s, %d threads)" % threads)
    ax.set_ylabel("|SPH - reference| / reference")
    ax.set_title("Thin fronts: error against run time")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "ep_thin_error_vs_time.png"), dpi=110)
    plt.close(fig)
    out.append("![Thin fronts: error against run time](verification/ep_thin_error_vs_time.png)\n")
    out.append("## Where a positive stencil exists\n")
    out.append("Rows without a consistent positive stencil (edges and corners; on random clouds "
               "interior rows too; they keep only their non-negative weights): first among their "
               "neighbours (`ep.widen=1`), then after the interior rows have looked up to twice "
               "the support (the default `widen: 2`); and the whole operator's explicit "
               "diffusion step limit, on a 3 mm cube at 0.25 mm with fibres along (1, 2, 3), "
               "d_f 3e-4: `build/bin/cardiosph run scenes/ep_slab.yaml --set \"geometry.size=[3 "
               "mm, 3 mm, 3 mm]\" --set \"fibres.direction=[1, 2, 3]\" --set "
               "ep.correction=positive --set ep.scheme=split --set time.end=0s` with the cloud "
               "(`geometry.fill`, and `sph.volumes=shepard` for random), support, ar and widen "
               "set. On a random cloud the step limit falls about ten times below the lattice's "
               "(its points come close, and a stencil may weigh a close pair heavily; `scheme: "
               "imex` takes those pairs out of the explicit step, the section below); the relaxed "
               "(blue-noise) cloud keeps it near the lattice's.\n")
    out.append(feasibility(R, table, quick))
    return "\n".join(out) + "\n"
