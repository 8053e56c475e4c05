#!/usr/bin/python3
"""Regenerates docs/VERIFICATION.md and its plots. Mechanics: the Land et al. 2015 benchmark
(problems 1-3) at several resolutions, error against wall time, and the effect of the kernel
and the integrator. Electrophysiology (verify_ep.py): the SPH Mitchell-Schaeffer slab against
an independent finite-difference solver, conduction velocities, the ventricle and the scar;
thin fronts on lattices and relaxed clouds (verify_ep_thin.py) and on uniform random clouds
(verify_ep_random.py).
The cardiac elastodynamics benchmark (verify_elastodynamics.py): Arostica et al. 2025, its six
cases at three resolutions, step 0B against finite elements. The independent finite-element
references (verify_fem.py, part `fem`): they take hours, so they are stored in
docs/verification/fem_reference.json, which only `--only fem` extends (`make verify` reads it).
Every number in the report comes from a run this script makes (or, for the finite elements,
made and stored); the command of each run is written next to its result.

    make verify                                   # the full study (hours on 2 cores)
    /usr/bin/python3 tools/verify/verify.py [--build build] [--threads 2] [--quick]
                                            [--only mech|ep|ep_thin|ep_random|ep_lv|ep_imaging|
                                                   elastodynamics|fem]
                                            [--docs docs] [--runs DIR] [--fem-jobs N]
                                            [--fem-budget MINUTES]

--quick runs tiny resolutions and writes BUILD/verify-quick: a smoke test of this script, not a
result. --only runs one part and writes BUILD/verify-<part> (docs/VERIFICATION.md holds both).
Needs python3-numpy, python3-matplotlib and python3-h5py (tools/install-deps.sh --verify).
"""
import argparse
import datetime
import hashlib
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import verify_ep  # noqa: E402
import verify_elastodynamics  # noqa: E402
import verify_fem  # noqa: E402
import verify_ep_lv  # noqa: E402
import verify_ep_random  # noqa: E402
import verify_ep_thin  # noqa: E402
import verify_incompressible  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
P1_REFERENCE_MM = 4.17  # the FEM consensus of Land et al. 2015 (MODEL.md section 8)
THESIS_P1 = [(1025, 4.707), (1836, 4.404), (4544, 4.217), (9100, 4.153), (15984, 4.152)]


class Runner:
    """Runs scenes with the cardiosph command and keeps each run's command and summary."""

    def __init__(self, build, threads, scratch, runs=None):
        self.cli = os.path.join(build, "bin", "cardiosph")
        self.threads = threads
        self.scratch = scratch
        self.count = 0
        # With runs (--runs DIR), every output folder is kept there under a name derived
        # from its command and the solver's sources, and a later study reuses a finished one:
        # a study of hours that stops (or whose report fails) goes on without rerunning.
        self.runs = runs
        self.version = solver_version()
        self.reused_minutes = 0.0  # what the reused runs took when they were made

    def command(self, scene, sets):
        """The command of a run as the report shows it (and as stores key it)."""
        cli = os.path.relpath(self.cli, ROOT)
        if cli.startswith(".."):
            cli = self.cli
        return " ".join([cli, "run", scene] +
                        ["--set " + (shlex.quote(s) if " " in s else s) for s in sets] +
                        ["--threads %d" % self.threads])

    def run(self, scene, sets, keep=False, allow_fail=False):
        """Runs a scene with --set overrides and returns its summary with the command; with
        keep, the output folder stays (summary["out"]) until drop(). With allow_fail a run
        that stops on a numerical failure returns its summary (status "failed", the error,
        and what it wrote before); any other failure ends the study."""
        self.count += 1
        shown = self.command(scene, sets)
        out = os.path.join(self.scratch, "run%03d" % self.count)
        if self.runs:
            key = hashlib.sha1((self.version + "\n" + shown).encode()).hexdigest()[:16]
            out = os.path.join(self.runs, key)
            done = self.reused(out, shown, keep)
            if done:
                return done
            shutil.rmtree(out, ignore_errors=True)
        args = [self.cli, "run", scene, "--quiet", "--threads", str(self.threads), "--out", out]
        for s in sets:
            args += ["--set", s]
        print("  " + shown, flush=True)
        started = datetime.datetime.now()
        proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True)
        failed = proc.returncode != 0
        if failed and not (allow_fail and os.path.exists(os.path.join(out, "summary.json"))):
            sys.exit("verify: this run failed:\n  %s\n%s" % (shown, proc.stderr.strip()))
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        if failed and summary.get("status") != "failed":
            sys.exit("verify: this run failed:\n  %s\n%s" % (shown, proc.stderr.strip()))
        summary["command"] = shown
        if self.runs:
            with open(os.path.join(out, "verify-run.json"), "w") as f:
                json.dump({"command": shown, "solver": self.version,
                           "minutes": (datetime.datetime.now() - started).total_seconds() / 60},
                          f)
        if keep:
            summary["out"] = out
        elif not self.runs:
            shutil.rmtree(out, ignore_errors=True)
        return summary

    def reused(self, out, shown, keep):
        """The summary of a finished run of this command and solver kept in --runs, or None."""
        try:
            with open(os.path.join(out, "verify-run.json")) as f:
                mark = json.load(f)
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
        except (OSError, ValueError):
            return None
        if mark.get("command") != shown or mark.get("solver") != self.version:
            return None
        print("  %s  (reused from %s)" % (shown, out), flush=True)
        self.reused_minutes += mark.get("minutes", 0.0)
        summary["command"] = shown
        if keep:
            summary["out"] = out
        return summary

    def drop(self, summary):
        out = summary.pop("out")
        if not self.runs:
            shutil.rmtree(out, ignore_errors=True)


def order_of_three(h, z):
    """Observed order p of z(h) = z_inf + C h^p through three resolutions h1 > h2 > h3,
    solved by bisection on the ratio of differences (the h need not be in geometric
    progression). None when the three are not monotone, or p is outside [0.05, 12]."""
    (h1, h2, h3), (z1, z2, z3) = h, z
    if (z1 - z2) * (z2 - z3) <= 0:
        return None
    r = (z1 - z2) / (z2 - z3)

    def g(p):
        return (h1 ** p - h2 ** p) / (h2 ** p - h3 ** p) - r

    lo, hi = 0.05, 12.0
    if g(lo) * g(hi) > 0:
        return None
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def convergence_table(h, labels, quantities):
    """Per quantity: the value at the finest resolution, the change from the next finest
    (absolute and relative), and the observed order of every three consecutive resolutions
    (h: the resolutions' lengths, coarse to fine; labels: how the table names them)."""
    head = ["quantity", "finest", "change, two finest", "relative"] + \
        ["order, %s" % "/".join(labels[k:k + 3]) for k in range(len(h) - 2)]
    rows = []
    for name, vals in quantities:
        orders = [order_of_three(h[k:k + 3], vals[k:k + 3]) for k in range(len(h) - 2)]
        d = abs(vals[-1] - vals[-2])
        rows.append([name, "%.4f" % vals[-1], "%.4f" % d, "%.2f%%" % (100 * d / abs(vals[-1]))] +
                    ["%.2f" % p if p is not None else "not monotone" for p in orders])
    return table(head, rows)


def z_of(summary, probe):
    return summary["probes"][probe]["final"]["x"][2] * 1e3


def machine():
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return "%s, %d cores, %s" % (model, os.cpu_count() or 0, platform.platform())


def git_version():
    """The commit, with "+changes" when tracked files other than this report's own outputs
    differ from it."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                             capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":!docs/VERIFICATION.md", ":!docs/verification"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        return rev + ("+changes" if dirty else "")
    except OSError:
        return "unknown"


# What a run's result depends on: the solver's sources and the scenes, not these scripts
# (a report can then be fixed and rerun on the kept runs of --runs).
SOLVER_PATHS = ["kernel", "plugins", "scenes", "CMakeLists.txt"]


def solver_version():
    """The last commit that changed the solver's sources or scenes, with a digest of their
    uncommitted changes where there are any."""
    rev = subprocess.run(["git", "log", "-1", "--format=%h", "--"] + SOLVER_PATHS, cwd=ROOT,
                         capture_output=True, text=True).stdout.strip() or "unknown"
    diff = subprocess.run(["git", "diff", "HEAD", "--"] + SOLVER_PATHS, cwd=ROOT,
                          capture_output=True).stdout
    return rev + ("+" + hashlib.sha1(diff).hexdigest()[:8] if diff else "")


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


# ---- problem 1 ------------------------------------------------------------------------

P1 = "scenes/land_p1_beam.yaml"


def p1_tip(summary):
    """The deformed z of (10, 0.5, 1) mm: interpolated on the `top` strain line, so that it
    is that point also when no particle sits there (an odd number of divisions)."""
    return summary["metrics"]["strains.top.10.z"] * 1e3


def study_p1(R, divisions, plot_path):
    runs = []
    for d in divisions:
        s = R.run(P1, ["geometry.divisions=%d" % d])
        runs.append((d, s))
    z = [p1_tip(s) for _, s in runs]
    rows = []
    for (d, s), zi in zip(runs, z):
        err = abs(zi - P1_REFERENCE_MM) / P1_REFERENCE_MM
        rows.append((d, s["particles"], steps_of(s), "%.1f" % s["wall_seconds"], "%.4f" % zi,
                     "%.2f" % (100 * err), "`%s`" % s["command"]))
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    wall = [s["wall_seconds"] for _, s in runs]
    err = [abs(zi - P1_REFERENCE_MM) / P1_REFERENCE_MM for zi in z]
    parts = [s["particles"] for _, s in runs]
    ax[0].loglog(wall, err, "o-", label="against 4.17 mm (FEM consensus)")
    self_err = [abs(zi - z[-1]) / abs(z[-1]) for zi in z[:-1]]
    ax[0].loglog(wall[:-1], self_err, "^:", label="against the finest run")
    ax[0].set_xlabel("wall time (s, %d threads)" % R.threads)
    ax[0].set_ylabel("relative error of the tip z")
    ax[0].set_title("Land P1: tip error against wall time")
    ax[1].loglog(parts, err, "o-", label="cardiosph, against 4.17 mm")
    tp = [n for n, _ in THESIS_P1]
    te = [abs(v - P1_REFERENCE_MM) / P1_REFERENCE_MM for _, v in THESIS_P1]
    ax[1].loglog(tp, te, "s--", label="thesis Table 5.2 (RK4)")
    ax[1].set_xlabel("particles")
    ax[1].set_title("Land P1: tip error against particles")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend()
    fig.tight_layout()
    fig.savefig(plot_path, dpi=110)
    plt.close(fig)
    conv = convergence_table([1.0 / d for d in divisions],
                             ["%d div." % d for d in divisions], [("tip z (mm)", z)])
    return runs, rows, conv


# ---- problems 2 and 3 -----------------------------------------------------------------

def study_ellipsoid(R, scene, layers, plot_path, title):
    """Resolutions 3 mm / n: n particle layers across the 3 mm wall, so every run has the
    same lattice structure (a whole number of layers)."""
    runs = []
    for n in layers:
        res = 3.0 / n
        s = R.run(scene, ["geometry.resolution=%.6gmm" % res])
        runs.append((res, s))
    h = [r for r, _ in runs]
    q = {
        "endo apex z (mm)": [z_of(s, "endo_apex") for _, s in runs],
        "epi apex z (mm)": [z_of(s, "epi_apex") for _, s in runs],
        "cavity volume (mL)": [s["metrics"]["lv.volume"] * 1e6 for _, s in runs],
    }
    rows = []
    for k, (res, s) in enumerate(runs):
        rows.append(["%.3g" % res, s["particles"], steps_of(s), "%.1f" % s["wall_seconds"]] +
                    ["%.4f" % q[name][k] for name in q] + ["`%s`" % s["command"]])
    fig, ax = plt.subplots(figsize=(6, 4.5))
    wall = [s["wall_seconds"] for _, s in runs]
    for name, vals in q.items():
        e = [abs(v - vals[-1]) / abs(vals[-1]) for v in vals[:-1]]
        ax.loglog(wall[:-1], e, "o-", label=name)
    ax.set_xlabel("wall time (s, %d threads)" % R.threads)
    ax.set_ylabel("|value - value at %.3g mm| / |value at %.3g mm|" % (h[-1], h[-1]))
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(plot_path, dpi=110)
    plt.close(fig)
    conv = convergence_table(h, ["%.3g mm" % x for x in h], list(q.items()))
    return runs, rows, conv


# ---- kernel and integrator --------------------------------------------------------------

def steps_of(s):
    """Integrator steps: a quasi-static run's relaxation iterates, else the kernel's steps."""
    return s["metrics"].get("mech.iterations_max", s["steps"])


def study_methods(R, divisions, dynamic_end, plot_path):
    """P1 with each kernel (quasi-static) and each integrator (Wendland C2)."""
    cases = []
    for kern in ["wendland_c2", "cubic_spline"]:
        for d in divisions:
            cases.append(("kernel " + kern, d, ["sph.kernel=" + kern, "geometry.divisions=%d" % d]))
    for integ in ["verlet", "rk4"]:
        for d in divisions:
            dyn = ["mech.damping=%.4g" % (dynamic_end[1] / d), "time.end=%s" % dynamic_end[0],
                   "time.dt=0", "mech.ramp=20ms"]
            cases.append(("integrator " + integ, d,
                          ["mech.integrator=" + integ, "geometry.divisions=%d" % d] + dyn))
    rows, series = [], {}
    for label, d, sets in cases:
        s = R.run(P1, sets)
        z = p1_tip(s)
        err = abs(z - P1_REFERENCE_MM) / P1_REFERENCE_MM
        rows.append((label, d, s["particles"], steps_of(s), "%.1f" % s["wall_seconds"],
                     "%.4f" % z, "%.2f" % (100 * err), "`%s`" % s["command"]))
        series.setdefault(label, []).append((s["wall_seconds"], err))
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for label, pts in series.items():
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", label=label)
    ax.set_xlabel("wall time (s, %d threads)" % R.threads)
    ax.set_ylabel("|z_tip - 4.17 mm| / 4.17 mm")
    ax.set_title("Land P1: kernel and integrator")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(plot_path, dpi=110)
    plt.close(fig)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--docs", default=None,
                    help="where VERIFICATION.md and verification/*.png go (default: docs, or "
                    "BUILD/verify-quick with --quick)")
    ap.add_argument("--only", choices=PARTS, default=None,
                    help="run one part only (written to BUILD/verify-<part> unless --docs)")
    ap.add_argument("--fem-jobs", type=int, default=1,
                    help="part fem: how many finite-element runs at once (each one process)")
    ap.add_argument("--fem-budget", type=float, default=None,
                    help="part fem: start no run after this many minutes (the next study "
                    "goes on from the stored file)")
    ap.add_argument("--runs", default=None,
                    help="keep every run's output in this folder and reuse the finished runs "
                    "of the same command and solver sources (a stopped study goes on from "
                    "there)")
    ap.add_argument("--quick", action="store_true",
                    help="tiny resolutions into a scratch folder (a smoke test of this script)")
    a = ap.parse_args()
    build = os.path.abspath(a.build)
    if not os.access(os.path.join(build, "bin", "cardiosph"), os.X_OK):
        sys.exit("verify: no %s/bin/cardiosph: build first (make build)" % build)
    scratch = tempfile.mkdtemp(prefix="cardiosph-verify-")
    default_docs = os.path.join(ROOT, "docs")
    if a.quick:
        default_docs = os.path.join(build, "verify-quick")
    elif a.only:
        default_docs = os.path.join(build, "verify-" + a.only)
    docs = os.path.abspath(a.docs or default_docs)
    figdir = os.path.join(docs, "verification")
    os.makedirs(figdir, exist_ok=True)
    R = Runner(build, a.threads, scratch,
               os.path.abspath(a.runs) if a.runs else None)
    if R.runs:
        os.makedirs(R.runs, exist_ok=True)
    # P3 stops at 6 layers: at its incompressible default a relaxation takes six times the
    # iterations of poisson_ratio 0.495, and 8 layers would take half an hour.
    if a.quick:
        p1_div, layers, p3_layers, meth_div, dyn = [2, 3, 4, 5], [2, 3, 4], [2, 3], [2], \
            ("5ms", 0.064)
    else:
        p1_div, layers, p3_layers, meth_div, dyn = [4, 5, 7, 9, 11, 13], [2, 3, 4, 5, 6, 8], \
            [2, 3, 4, 5, 6], [4, 5, 7], DYNAMIC
    started = datetime.datetime.now()
    mech = ep = None
    fem = None
    # The finite-element references take hours: their results are stored, and only
    # `--only fem` (or --quick, on tiny meshes) reruns them, before the parts that read them.
    if a.only == "fem" or a.quick:
        print("fem references", flush=True)
        fem = verify_fem.study(a.quick, scratch, figdir, table, a.fem_jobs, a.fem_budget)
    if a.only in (None, "mech"):
        print("problem 1", flush=True)
        p1_runs, p1_rows, p1_conv = study_p1(R, p1_div,
                                             os.path.join(figdir, "p1_error_vs_time.png"))
        print("problem 2", flush=True)
        p2_runs, p2_rows, p2_conv = study_ellipsoid(
            R, "scenes/land_p2_inflation.yaml", layers,
            os.path.join(figdir, "p2_error_vs_time.png"),
            "Land P2: distance to the extrapolated value")
        print("problem 3", flush=True)
        p3_runs, p3_rows, p3_conv = study_ellipsoid(
            R, "scenes/land_p3_contraction.yaml", p3_layers,
            os.path.join(figdir, "p3_error_vs_time.png"),
            "Land P3: distance to the extrapolated value")
        print("problem 3, incompressible limit", flush=True)
        incomp = verify_incompressible.study(R, "0.6mm" if not a.quick else "1.5mm", a.quick,
                                             table)[0]
        print("kernel and integrator", flush=True)
        m_rows = study_methods(R, meth_div, dyn, os.path.join(figdir, "methods_error_vs_time.png"))
        mech = (p1_runs, p1_rows, p1_conv, p2_rows, p2_conv, p3_rows, p3_conv, m_rows, dyn,
                incomp)
    if a.only in (None, "ep"):
        ep = verify_ep.study(R, build, a.threads, a.quick, figdir, plt, table, order_of_three)
    thin = None
    if a.only in (None, "ep_thin"):
        print("ep, thin fronts", flush=True)
        thin = verify_ep_thin.study(R, build, a.threads, a.quick, figdir, plt, table)
    rnd = None
    if a.only in (None, "ep_random"):
        print("ep, a uniform random cloud", flush=True)
        rnd = verify_ep_random.study(R, build, a.threads, a.quick, table)
    lv = None
    if a.only in (None, "ep_lv"):
        print("ep, the LV with thin fronts", flush=True)
        lv = verify_ep_lv.study(R, a.quick, figdir, plt, table, order_of_three)
    img = None
    if a.only in (None, "ep_imaging"):
        print("ep, a cloud from a surface", flush=True)
        img = verify_ep_lv.study_imaging(R, a.quick, table, order_of_three)
    ed = None
    if a.only in (None, "elastodynamics"):
        print("elastodynamics", flush=True)
        ed = verify_elastodynamics.study(R, a.quick, figdir, plt, table)
    minutes = (datetime.datetime.now() - started).total_seconds() / 60
    # Each part goes to verification/<part>.md with its own stamp; VERIFICATION.md is the
    # parts found there, so that one part can be regenerated alone (--only PART --docs docs).
    stamp = stamp_of(a, minutes, R.reused_minutes)
    for name, text in (("mech", render(*mech) if mech else None), ("ep", ep),
                       ("ep_thin", thin), ("ep_random", rnd), ("ep_lv", lv), ("ep_imaging", img),
                       ("elastodynamics", ed), ("fem", fem)):
        if text:
            with open(os.path.join(figdir, name + ".md"), "w") as f:
                f.write(stamp + "\n\n" + text)
    report = header(a)
    for name in PARTS:
        path = os.path.join(figdir, name + ".md")
        if os.path.exists(path):
            with open(path) as f:
                report += "\n" + f.read()
    with open(os.path.join(docs, "VERIFICATION.md"), "w") as f:
        f.write(report)
    print("wrote %s (%.1f min)" % (os.path.join(docs, "VERIFICATION.md"), minutes))
    shutil.rmtree(scratch, ignore_errors=True)


# The dynamic integrators run P1 as a damped dynamic problem: the load ramp (20 ms) and a
# hold until time.end, with mass-proportional damping xi_d = DYNAMIC[1] / divisions. The
# damping rate c_d = xi_d sqrt(E / rho) / h is then the same at every resolution (h is
# proportional to 1 / divisions): about critical for the first bending mode, which settles
# in 220 ms at 4 divisions.
DYNAMIC = ("250ms", 0.032)


PARTS = ["mech", "ep", "ep_thin", "ep_random", "ep_lv", "ep_imaging", "elastodynamics", "fem"]


def header(a):
    return ("# Verification\n\nGenerated by `make verify` (`/usr/bin/python3 "
            "tools/verify/verify.py`), in parts: each part below says the command, date and "
            "commit that produced it (`--only PART --docs docs` regenerates one). Wall times "
            "are the runs' own `wall_seconds` (summary.json): setup, the solve and the "
            "output.%s\n" %
            ("\n\n**--quick: tiny resolutions, a smoke test of the script; not a result.**"
             if a.quick else ""))


def stamp_of(a, minutes, reused):
    cmd = "/usr/bin/python3 tools/verify/verify.py" + (" --only " + a.only if a.only else "")
    took = "in %.1f minutes" % minutes
    if reused > 0:
        took += (" (besides %.1f minutes of runs made earlier by the same solver sources and "
                 "reused: `--runs`, stored records)" % reused)
    return ("_Generated by `%s` on %s, commit %s, %s; machine: %s; %d threads._" %
            (cmd, datetime.date.today().isoformat(), git_version(), took, machine(),
             a.threads))


def render(p1_runs, p1_rows, p1_conv, p2_rows, p2_conv, p3_rows, p3_conv, m_rows, dyn, incomp):
    big = [(s["particles"], abs(p1_tip(s) - P1_REFERENCE_MM) / P1_REFERENCE_MM)
           for _, s in p1_runs if s["particles"] >= 9000]
    within = all(e < 0.01 for _, e in big) and big
    big_txt = ", ".join("%d particles: %.2f%%" % (n, 100 * e) for n, e in big) or "none run"
    el_head = ["resolution (mm)", "particles", "steps", "wall (s)", "endo apex z (mm)",
               "epi apex z (mm)", "cavity volume (mL)", "command"]
    L = []
    L.append("# Mechanics: the Land et al. 2015 cardiac mechanics benchmark\n")
    L.append("Every scene runs to its static state with the quasi-static solver (dynamic "
             "relaxation with kinetic damping, stopping at a residual of 1e-6) unless the row "
             "says otherwise. Each row gives the command that produced it, to run from the "
             "repository root (add `--out DIR` to keep the output). The observed order of "
             "three consecutive resolutions h1 > h2 > h3 is the p for which "
             "z(h) = z_inf + C h^p passes through all three; where the three are not "
             "monotone, the differences are below the discretisation's irregularity from one "
             "cloud to the next, and no order can be read from them.\n")
    L.append("## Problem 1: the bending beam\n")
    L.append("`scenes/land_p1_beam.yaml`: Guccione C = 2 kPa, bf = 8, bt = 2, bfs = 4, a "
             "follower pressure of 4 Pa on z = 0, x = 0 clamped. The tip is the deformed z of "
             "(10, 0.5, 1) mm, read from the `top` strain line, which samples that point "
             "exactly. The reference is the FEM consensus of Land et al. 2015, %.2f mm; the "
             "divisions 4, 5, 7, 9, 11 give the thesis' particle counts.\n" % P1_REFERENCE_MM)
    L.append(table(["divisions", "particles", "steps", "wall (s)", "tip z (mm)",
                    "error against 4.17 mm (%)", "command"], p1_rows) + "\n")
    L.append("The thesis (Table 5.2, RK4): " +
             ", ".join("%d particles %.3f mm" % t for t in THESIS_P1) + ".\n")
    L.append("Self-convergence (h = 1 mm / divisions):\n")
    L.append(p1_conv + "\n")
    L.append("Within 1%% of %.2f mm at 9,000 particles or more: **%s** (%s).\n" %
             (P1_REFERENCE_MM, "yes" if within else "no", big_txt))
    L.append("![P1 error against wall time](verification/p1_error_vs_time.png)\n")
    for name, scene, rows, conv, png in [
            ("Problem 2: passive inflation", "scenes/land_p2_inflation.yaml", p2_rows, p2_conv,
             "p2_error_vs_time.png"),
            ("Problem 3: inflation and active contraction", "scenes/land_p3_contraction.yaml",
             p3_rows, p3_conv, "p3_error_vs_time.png")]:
        L.append("## %s\n" % name)
        L.append("`%s` at resolutions 3 mm / n, n particle layers across the 3 mm wall, so "
                 "that the lattice keeps its structure from one resolution to the next. With "
                 "no published reference value to cite here, the error is measured against the "
                 "finest run (self-convergence).\n" % scene)
        L.append(table(el_head, rows) + "\n")
        L.append(conv + "\n")
        L.append("![%s](verification/%s)\n" % (name, png))
    L.append(incomp)
    L.append("## Kernel and integrator\n")
    L.append("Problem 1 at several resolutions. The kernels (Wendland C2, cubic B-spline) "
             "with the same target neighbour count, 20, and the quasi-static solver. The "
             "integrators (velocity Verlet, RK4) as a damped dynamic problem: the load ramp "
             "of 20 ms, then a hold until t = %s, with mass-proportional damping "
             "xi_d = %g / divisions (the same damping rate at every resolution, about "
             "critical for the first bending mode); the tip is read at the end. Their error "
             "includes what motion is left at that time, so it measures how fast each reaches "
             "the static state as well as the discretisation.\n" % dyn)
    L.append(table(["case", "divisions", "particles", "steps", "wall (s)", "tip z (mm)",
                    "error against 4.17 mm (%)", "command"], m_rows) + "\n")
    L.append("![Kernel and integrator](verification/methods_error_vs_time.png)\n")
    return "\n".join(L)


if __name__ == "__main__":
    main()
