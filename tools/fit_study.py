#!/usr/bin/python3
"""Recovery of known passive parameters by `cardiosph fit` (docs/RESULTS.md, "Fitting the
passive law"), after the thesis' Table 7.1.

Synthetic tracks: scenes/fit_passive.yaml run with known parameters (the thesis' fitted
values, C = 0.5439 kPa, bf = 28.52, bt = 2.39, bfs = 15.85), 200 random material points at
the scene's four frames, plus Gaussian noise of sigma per coordinate (frame 0 included).
Each fit starts from the scene's Omens et al. 1993 values and fits C, bf, bt and bfs (as
logarithms), with the stopping tolerances tightened (--ftol 1e-6 mm, --xtol-rel 1e-6) so that
the budget of simulations, not the default tolerance, ends the noise-free fits. The table gives, after a number of simulations, the best RMSD so far and the
relative error of each parameter at that point.

The same with only C and bf fitted (bt and bfs known: set to their true values), and the Cramer-Rao bound of the errors
from the tracks' sensitivities at the truth, which says how much each noise level allows.

Usage: tools/fit_study.py [--build build] [--out out/fit_study] [--docs docs] [--threads 2]
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time

TRUTH = {"C": 543.9, "bf": 28.52, "bt": 2.39, "bfs": 15.85}
START = {"C": 1200.0, "bf": 26.7, "bt": 2.0, "bfs": 14.7}
NOISE = [0.0, 0.05, 0.1, 0.2]  # mm
# (method, fitted parameters, noise in mm); 300 simulations at most each
RUNS = [("bobyqa", "C,bf,bt,bfs", s) for s in NOISE] + \
       [("nelder-mead", "C,bf,bt,bfs", s) for s in (0.0, 0.1)] + \
       [("bobyqa", "C,bf", s) for s in NOISE]
BUDGET = 300
EPS = 1e-3  # the relative step of the sensitivities
CHECKPOINTS = [10, 25, 50, 100, 200, 300]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default="build")
    ap.add_argument("--out", default="out/fit_study")
    ap.add_argument("--docs", default=None, help="write results/fit_recovery.{md,png} here")
    ap.add_argument("--threads", default="2")
    a = ap.parse_args()
    cli = os.path.join(a.build, "bin", "cardiosph")
    scene = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenes",
                         "fit_passive.yaml")
    os.makedirs(a.out, exist_ok=True)

    def record(name, params, sigma):
        tracks = os.path.join(a.out, name + ".csv")
        if not os.path.exists(tracks):
            cmd = [cli, "run", scene, "--quiet", "--threads", a.threads,
                   "--out", os.path.join(a.out, "run_" + name)]
            for k, v in params.items():
                cmd += ["--set", "mech.law.%s=%.17g" % (k, v)]
            cmd += ["--set", "synth.plugin=mech/point_tracks", "--set", "synth.record=" + tracks,
                    "--set", "synth.points=200", "--set", "synth.noise=%g mm" % sigma,
                    "--set", "synth.seed=7"]
            subprocess.run(cmd, check=True)
        return tracks

    # The sensitivities of the tracks to each log-parameter at the truth (the same points:
    # the same seed), for the Cramer-Rao bound of the errors that a noise allows.
    base = read_tracks(record("tracks_0mm", TRUTH, 0.0))
    J = []
    for k in TRUTH:
        p = dict(TRUTH)
        p[k] *= math.exp(EPS)
        J.append([(v - b) / EPS for v, b in zip(read_tracks(record("sens_" + k, p, 0.0)), base)])
    bound = cramer_rao(J)
    # the RMSD at the truth for each noise level: the floor that the noise sets
    floor = {}
    for sigma in NOISE:
        out = os.path.join(a.out, "truth_rmsd_%gmm" % sigma)
        cmd = [cli, "run", scene, "--quiet", "--threads", a.threads, "--out", out,
               "--set", "t.plugin=mech/point_tracks",
               "--set", "t.data=" + record("tracks_%gmm" % sigma, TRUTH, sigma)]
        for k, v in TRUTH.items():
            cmd += ["--set", "mech.law.%s=%.17g" % (k, v)]
        subprocess.run(cmd, check=True)
        with open(os.path.join(out, "summary.json")) as f:
            floor[sigma] = json.load(f)["metrics"]["t.rmsd"]
    bound["floor"] = floor
    rows = []
    for method, params, sigma in RUNS:
        tracks = record("tracks_%gmm" % sigma, TRUTH, sigma)
        out = os.path.join(a.out, "%s_%s_%gmm" % (method, params.replace(",", ""), sigma))
        t0 = time.time()
        cmd = [cli, "fit", scene, "--data", tracks, "--params", params, "--method", method,
               "--max-evals", str(BUDGET), "--ftol", "1e-6 mm", "--xtol-rel", "1e-6",
               "--out", out, "--threads", a.threads, "--quiet"]
        for k in TRUTH:  # the parameters not fitted are known: set to the truth
            if k not in params.split(","):
                cmd += ["--set", "mech.law.%s=%.17g" % (k, TRUTH[k])]
        print(" ".join(cmd), file=sys.stderr)
        subprocess.run(cmd, check=True)
        wall = time.time() - t0
        with open(os.path.join(out, "evals.csv")) as f:
            ev = list(csv.DictReader(f))
        res = {}
        with open(os.path.join(out, "result.txt")) as f:
            for line in f:
                w = line.split()
                if w[0] == "stop":
                    res["stop"] = " ".join(w[1:])
        rows.append((method, params, sigma, ev, res.get("stop", "?"), wall))
    report(rows, bound, a)


def read_tracks(path):
    """The positions (m) of frames after 0, in file order."""
    with open(path) as f:
        rows = [r for r in csv.DictReader(l for l in f if not l.startswith("#"))]
    return [1e-3 * float(r[c]) for r in rows if r["frame"] != "0" for c in ("x_mm", "y_mm", "z_mm")]


def cramer_rao(J, frames=4, points=200):
    """The standard deviation per unit noise (1 m per coordinate) of the least-squares
    estimate of the log-parameters, linearised at the truth: the sandwich
    (A^T A)^-1 A^T S A (A^T A)^-1 with A the tracks' sensitivities and S the covariance of the
    residuals. A point's residual in frame k is F n0 - nk (n0 the noise of frame 0, which
    moves the material point, nk that of frame k), so with F close to I its covariance over
    the frames is (1 1^T + I) per coordinate. For the four parameters and for C and bf
    alone; and the condition number of A^T A."""
    import numpy as np
    A = np.array(J).T  # rows: frame-major, then point, then coordinate
    S = np.ones((frames, frames)) + np.eye(frames)
    out = {"cond": np.linalg.cond(A.T @ A)}
    for name, cols in (("C,bf,bt,bfs", [0, 1, 2, 3]), ("C,bf", [0, 1])):
        B = A[:, cols].reshape(frames, points, 3, len(cols))
        M = np.einsum("fpcj,fpck->jk", B, B)
        mid = np.einsum("fpcj,fg,gpck->jk", B, S, B)
        Mi = np.linalg.inv(M)
        out[name] = np.sqrt(np.diag(Mi @ mid @ Mi))
    return out


def best_until(ev, n):
    best = None
    for e in ev[:n]:
        if e["status"] == "ok" and (best is None or float(e["rmsd_m"]) < float(best["rmsd_m"])):
            best = e
    return best


def report(rows, bound, a):
    lines = ["| method | parameters | noise (mm) | simulations | RMSD (mm) | " +
             " | ".join("%s error" % n for n in TRUTH) + " |",
             "|---|---|---|---|---|" + "---|" * len(TRUTH)]
    start_err = " | ".join("%+.1f%%" % (100 * (START[n] / TRUTH[n] - 1)) for n in TRUTH)
    lines.append("| (start: Omens et al. 1993) | | | 1 | | %s |" % start_err)
    summary = []
    final = ["| method | parameters | noise (mm) | simulations | RMSD (mm) | RMSD at the truth "
             "(mm) | " + " | ".join("%s error (expected 1 sd)" % n for n in TRUTH) + " |",
             "|---|---|---|---|---|---|" + "---|" * len(TRUTH)]
    for method, params, sigma, ev, stop, wall in rows:
        names = params.split(",")
        b = best_until(ev, len(ev))
        cells = []
        for i, n in enumerate(TRUTH):
            if n not in names:
                cells.append("(known)")
                continue
            sd = bound[params][names.index(n)] * sigma * 1e-3
            cells.append("%+.2f%%%s" % (100 * (float(b[n]) / TRUTH[n] - 1),
                                        " (%.1f%%)" % (100 * sd) if sigma > 0 else ""))
        final.append("| %s | %s | %g | %d | %.4f | %.4f | %s |" % (
            method, params, sigma, len(ev), float(b["rmsd_m"]) * 1e3,
            bound["floor"][sigma] * 1e3, " | ".join(cells)))
    for method, params, sigma, ev, stop, wall in rows:
        names = params.split(",")
        n_ev = len(ev)
        marks = sorted(set([c for c in CHECKPOINTS if c < n_ev] + [n_ev]))
        for c in marks:
            b = best_until(ev, c)
            errs = " | ".join("%+.2f%%" % (100 * (float(b[n]) / TRUTH[n] - 1)) if n in names
                              else "(known)" for n in TRUTH)
            lines.append("| %s | %s | %g | %d%s | %.4f | %s |" % (
                method, params, sigma, c, " (stop)" if c == n_ev else "",
                float(b["rmsd_m"]) * 1e3, errs))
        total = sum(float(e["wall_seconds"]) for e in ev)
        summary.append("- %s on %s, noise %g mm: %d simulations, stopped: %s; %.0f s of "
                       "simulation, %.2f s each." % (method, params, sigma, n_ev, stop, total,
                                                     total / max(1, n_ev)))
    crb = ["| parameters | noise (mm) | " + " | ".join("%s, 1 sd" % n for n in TRUTH) + " |",
           "|---|---|" + "---|" * len(TRUTH)]
    for params in ("C,bf,bt,bfs", "C,bf"):
        for sigma in NOISE[1:]:
            sd = bound[params] * sigma * 1e-3
            cells = ["%.2f%%" % (100 * sd[i]) if i < len(sd) else "(known)"
                     for i in range(len(TRUTH))]
            crb.append("| %s | %g | %s |" % (params, sigma, " | ".join(cells)))
    floors = ", ".join("%.4f mm at %g mm" % (1e3 * v, k) for k, v in bound["floor"].items())
    text = ("\n".join(final) + "\n\nAfter a number of simulations, the best so far:\n\n" +
            "\n".join(lines) + "\n\n" + "\n".join(summary) + "\n\nThe RMSD at the true "
            "parameters, the floor each noise sets: %s.\n\nThe expected errors: the standard "
            "deviation of the least-squares estimate of the log-parameters, linearised at the "
            "truth (the tracks' sensitivities J from steps of %g in each log-parameter, and the "
            "residuals' covariance with frame 0's noise, which moves the material points: "
            "(J^T J)^-1 J^T S J (J^T J)^-1). The condition number of J^T J for the four "
            "parameters: %.3g.\n\n%s\n" % (floors, EPS, bound["cond"], "\n".join(crb)))
    print(text)
    if a.docs:
        os.makedirs(os.path.join(a.docs, "results"), exist_ok=True)
        with open(os.path.join(a.docs, "results", "fit_recovery.md"), "w") as f:
            f.write(text)
        plot(rows, os.path.join(a.docs, "results", "fit_recovery.png"))


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(TRUTH)
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(16, 3.6))
    for method, params, sigma, ev, _, _ in rows:
        n = list(range(1, len(ev) + 1))
        bests = [best_until(ev, k) for k in n]
        style = ("-" if method == "bobyqa" else "--") if params != "C,bf" else ":"
        label = "%s %s, %g mm" % (method, params, sigma)
        axes[0].semilogy(n, [float(b["rmsd_m"]) * 1e3 for b in bests], style, label=label)
        for i, p in enumerate(names):
            if p in params.split(","):
                axes[i + 1].semilogy(n, [max(1e-5, abs(float(b[p]) / TRUTH[p] - 1))
                                         for b in bests], style, label=label)
    axes[0].set_title("best RMSD (mm)")
    for i, p in enumerate(names):
        axes[i + 1].set_title("|%s / true - 1|" % p)
    for ax in axes:
        ax.set_xlabel("simulations")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
