"""The electrophysiology part of docs/VERIFICATION.md (called by verify.py).

The SPH Mitchell-Schaeffer plug-in on the slab of the N-version benchmark (Niederer et al.
2011; 20 x 7 x 3 mm, fibres along x, a 1.5 mm corner cube stimulated) against tools/ep_grid,
an independent finite-difference solver of the same equations on a regular grid: activation
times over the whole slab, at the far corner and along the diagonal, and conduction velocities
along and across the fibres with planar stimuli. Then the idealised LV and the scar scenes.
"""
import json
import os
import subprocess
import sys

import numpy as np

SLAB = "scenes/ep_slab.yaml"
LV = "scenes/ep_lv.yaml"
SCAR = "scenes/ep_lv_scar.yaml"
SIZE = np.array([20e-3, 7e-3, 3e-3])
P8 = np.array([20e-3, 7e-3, 3e-3])
# Planar stimuli: the face x = 0 (along the fibres) or y = 0 (across), and where the velocity
# is read, on the slab's centre line.
PLANAR = {
    "along": ("x0", [-1, -1, -1], [0, 1, 1], (np.array([5e-3, 3.5e-3, 1.5e-3]),
                                              np.array([15e-3, 3.5e-3, 1.5e-3]))),
    "across": ("y0", [-1, -1, -1], [1, 0, 1], (np.array([10e-3, 2e-3, 1.5e-3]),
                                               np.array([10e-3, 6e-3, 1.5e-3]))),
}


def _h5():
    try:
        import h5py
    except ImportError:
        sys.exit("verify: needs python3-h5py (tools/install-deps.sh --verify installs it)")
    return h5py


def read_map(out):
    """X and activation_time of the last output step of a run folder."""
    h5py = _h5()
    with h5py.File(os.path.join(out, "run.h5"), "r") as f:
        steps = sorted(f["steps"].keys())
        X = f["static"]["X"][:] if "X" in f["static"] else None  # fields that never change
        t = None
        for s in steps:
            g = f["steps"][s]
            if "X" in g:
                X = g["X"][:]
            if "activation_time" in g:
                t = g["activation_time"][:]
    return X.reshape(-1, 3), t


def lattice(X, t):
    """A vertex-lattice cloud's values as a (nx, ny, nz) array and its spacings."""
    lo, hi = X.min(axis=0), X.max(axis=0)
    n = []
    for a in range(3):
        n.append(len(np.unique(np.round((X[:, a] - lo[a]) / (hi[a] - lo[a]) * 1e6))))
    h = (hi - lo) / (np.array(n) - 1)
    idx = np.rint((X - lo) / h).astype(int)
    grid = np.full(n, np.nan)
    grid[idx[:, 0], idx[:, 1], idx[:, 2]] = t
    return grid, h


def trilinear(grid, h, P):
    """Values of a vertex-grid field (origin 0, spacings h) at points P (m x 3)."""
    n = np.array(grid.shape)
    u = np.clip(P / h, 0, n - 1 - 1e-9)
    i = np.minimum(np.floor(u).astype(int), n - 2)
    f = u - i
    out = 0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = ((f[:, 0] if dx else 1 - f[:, 0]) * (f[:, 1] if dy else 1 - f[:, 1]) *
                     (f[:, 2] if dz else 1 - f[:, 2]))
                out = out + w * grid[i[:, 0] + dx, i[:, 1] + dy, i[:, 2] + dz]
    return out


class Grid:
    """Runs tools/ep_grid (build/bin/ep_grid)."""

    def __init__(self, build, threads, scratch):
        self.exe = os.path.join(build, "bin", "ep_grid")
        self.threads = threads
        self.scratch = scratch
        self.count = 0

    def run(self, dx, end, stim_lo=(0, 0, 0), stim_hi=(1.5e-3, 1.5e-3, 1.5e-3)):
        self.count += 1
        out = os.path.join(self.scratch, "grid%03d.npy" % self.count)
        args = ["--dx", "%g" % dx, "--end", "%g" % end,
                "--stim-min"] + ["%g" % v for v in stim_lo] + \
            ["--stim-max"] + ["%g" % v for v in stim_hi]
        shown = " ".join(["build/bin/ep_grid"] + args + ["--threads %d" % self.threads])
        print("  " + shown, flush=True)
        proc = subprocess.run([self.exe, "--out", out, "--threads", str(self.threads)] + args,
                              capture_output=True, text=True)
        if proc.returncode != 0:
            sys.exit("verify: this run failed:\n  %s\n%s" % (shown, proc.stderr.strip()))
        meta = json.loads(proc.stdout)
        t = np.load(out)
        os.remove(out)
        meta["command"] = shown
        return t, np.array(meta["spacing"]), meta


def corner_sets(dx, ratio, end, correction="tensor"):
    """The slab at spacing dx with a support of `ratio` spacings; the operator's correction is
    always named, so that a change of the scene's default does not change a study's runs."""
    return ["geometry.spacing=%.6gmm" % (dx * 1e3), "sph.support_radius=%.6gmm" % (ratio * dx * 1e3),
            "time.end=%s" % end, "output.fields=[X, activation_time]", "ep.correction=%s" % correction]


def slab_errors(X, t, ref, href):
    """L2 and max difference (s) of the SPH activation times against the reference grid
    interpolated at the particles; particles that never activated are counted apart."""
    ok = t >= 0
    d = t[ok] - trilinear(ref, href, X[ok])
    return np.sqrt(np.mean(d * d)), np.max(np.abs(d)), int((~ok).sum())


def diagonal(grid, h, k=41):
    s = np.linspace(0, 1, k)[:, None]
    return trilinear(grid, h, s * SIZE[None, :])


def fit_order(h, e):
    """Least-squares slope of log e against log h."""
    h, e = np.asarray(h, float), np.asarray(e, float)
    m = e > 0
    if m.sum() < 2:
        return None
    return float(np.polyfit(np.log(h[m]), np.log(e[m]), 1)[0])


def study(R, build, threads, quick, figdir, plt, table, order_of_three):
    """The EP part of the report, as Markdown; R runs scenes, plt, table and order_of_three
    are verify.py's."""
    G = Grid(build, threads, R.scratch)
    end = "70ms"
    if quick:
        grid_dx, sph_dx, ratios, ks_dx, cv_dx, cv_grid = [0.5e-3, 0.25e-3], [0.5e-3, 1e-3 / 3], \
            [2.5, 3.0], [0.5e-3], [0.5e-3], [0.5e-3, 0.25e-3]
        rnd_dx, hs_dx, rw_dx = [0.5e-3], [0.5e-3], [0.5e-3]
    else:
        grid_dx = [0.4e-3, 0.2e-3, 0.1e-3, 0.05e-3]
        sph_dx = [0.5e-3, 1e-3 / 3, 0.25e-3, 0.2e-3, 1e-3 / 6, 0.125e-3]
        ratios, ks_dx = [2.0, 2.5, 3.0, 4.0], [0.25e-3, 1e-3 / 6]
        cv_dx, cv_grid = [0.25e-3, 1e-3 / 6, 0.125e-3], [0.4e-3, 0.2e-3, 0.1e-3]
        rnd_dx, hs_dx, rw_dx = [1e-3 / 3, 0.25e-3, 1e-3 / 6], [0.25e-3, 1e-3 / 6], \
            [1e-3 / 3, 0.25e-3]
    L = []

    # -- the reference and its own convergence
    print("EP: grid reference", flush=True)
    grids = [G.run(dx, 0.07) for dx in grid_dx]
    ref, href, refmeta = grids[-1]
    g_rows = []
    for t, h, meta in grids:
        l2, mx = np.nan, np.nan
        if meta is not refmeta:
            d = diagonal(t, h) - diagonal(ref, href)
            l2, mx = np.sqrt(np.mean(d * d)), np.max(np.abs(d))
        g_rows.append(["%.3g" % (h[0] * 1e3), "%d x %d x %d" % tuple(meta["nodes"]), meta["steps"],
                       "%.1f" % meta["wall_seconds"], "%.3f" % (1e3 * t[-1, -1, -1]),
                       "-" if np.isnan(l2) else "%.3f" % (1e3 * l2),
                       "-" if np.isnan(mx) else "%.3f" % (1e3 * mx), "`%s`" % meta["command"]])
    gp8 = [1e3 * t[-1, -1, -1] for t, _, _ in grids]

    # -- SPH at a fixed support / spacing ratio of 3
    print("EP: SPH resolutions", flush=True)
    runs = []
    for dx in sph_dx:
        s = R.run(SLAB, corner_sets(dx, 3.0, end), keep=True)
        X, t = read_map(s["out"])
        R.drop(s)
        runs.append((dx, 3.0, s, X, t))
    # the scene's default since issue 10: correction positive, a support of 2 spacings
    pos_runs = []
    for dx in sph_dx:
        s = R.run(SLAB, corner_sets(dx, 2.0, end, "positive"), keep=True)
        X, t = read_map(s["out"])
        R.drop(s)
        pos_runs.append((dx, 2.0, s, X, t))
    ks_runs = []
    for dx in ks_dx:
        for ratio in ratios:
            hit = [r for r in runs if abs(r[0] - dx) < 1e-12 and r[1] == ratio]
            if hit:
                ks_runs.append(hit[0])
                continue
            s = R.run(SLAB, corner_sets(dx, ratio, end), keep=True)
            X, t = read_map(s["out"])
            R.drop(s)
            ks_runs.append((dx, ratio, s, X, t))

    def row(r, lattice_cloud=True):
        dx, ratio, s, X, t = r
        l2, mx, never = slab_errors(X, t, ref, href)
        if lattice_cloud:
            grid, h = lattice(X, t)
            dd = diagonal(grid, h) - diagonal(ref, href)
        else:
            dd = np.array([np.nan])
        p8 = t[np.argmin(np.linalg.norm(X - P8, axis=1))]
        return dict(dx=dx, ratio=ratio, s=s, l2=l2, mx=mx, never=never, p8=p8,
                    diag=np.max(np.abs(dd)))

    # the Hessian operator at two spacings
    hs_runs = []
    for kern in ["mueller_viscosity", "wendland_c2"]:
        for dx in hs_dx:
            s = R.run(SLAB, corner_sets(dx, 3.0, end) + ["ep.operator=hessian", "sph.kernel=" + kern],
                      keep=True)
            X, t = read_map(s["out"])
            R.drop(s)
            hs_runs.append((dx, 3.0, s, X, t))

    # random clouds (Shepard volumes), the same support ratio
    rnd_runs = []
    for dx in rnd_dx:
        s = R.run(SLAB, corner_sets(dx, 3.0, end) + ["geometry.fill=random", "sph.volumes=shepard"],
                  keep=True)
        X, t = read_map(s["out"])
        R.drop(s)
        rnd_runs.append((dx, 3.0, s, X, t))

    # the weights correction on a random cloud (consistent in the interior; a global solve)
    rw_runs = []
    for dx in rw_dx:
        s = R.run(SLAB, corner_sets(dx, 3.0, end, "weights") +
                  ["geometry.fill=random", "sph.volumes=shepard"], keep=True)
        X, t = read_map(s["out"])
        R.drop(s)
        rw_runs.append((dx, 3.0, s, X, t))

    res = [row(r) for r in runs]
    pos = [row(r) for r in pos_runs]

    def lat_l2(dx):
        hit = [r["l2"] for r in res if abs(r["dx"] - dx) < 1e-12]
        return hit[0] if hit else np.nan

    ks = [row(r) for r in ks_runs]
    rnd = [row(r, lattice_cloud=False) for r in rnd_runs]
    hs = [row(r) for r in hs_runs]
    rw = [row(r, lattice_cloud=False) for r in rw_runs]

    def fmt(r):
        return ["%.3g" % (r["dx"] * 1e3), "%.3g" % (r["ratio"] * r["dx"] * 1e3),
                r["s"]["particles"], r["s"]["steps"], "%.1f" % r["s"]["wall_seconds"],
                "never" if r["p8"] < 0 else "%.3f" % (1e3 * r["p8"]), "%.3f" % (1e3 * r["l2"]),
                "%.3f" % (1e3 * r["mx"]),
                "-" if np.isnan(r["diag"]) or r["p8"] < 0 else "%.3f" % (1e3 * r["diag"]), r["never"],
                "`%s`" % r["s"]["command"]]

    head = ["spacing (mm)", "support (mm)", "particles", "steps", "wall (s)", "p8 (ms)",
            "L2 (ms)", "max (ms)", "diagonal max (ms)", "not activated", "command"]
    order_l2 = fit_order([r["dx"] for r in res[-3:]], [r["l2"] for r in res[-3:]])
    order_p8 = fit_order([r["dx"] for r in res[-3:]],
                         [abs(r["p8"] - ref[-1, -1, -1]) for r in res[-3:]])
    pos_l2 = fit_order([r["dx"] for r in pos[-3:]], [r["l2"] for r in pos[-3:]])
    pos_p8 = fit_order([r["dx"] for r in pos[-3:]],
                       [abs(r["p8"] - ref[-1, -1, -1]) for r in pos[-3:]])

    # -- conduction velocities with planar stimuli
    print("EP: conduction velocities", flush=True)
    cv_rows = []
    cv = {}
    for name, (face, lo, hi, (pa, pb)) in PLANAR.items():
        for dx in cv_grid:
            t, h, meta = G.run(dx, 0.05, lo, hi)
            ta, tb = trilinear(t, h, np.array([pa, pb]))
            v = np.linalg.norm(pb - pa) / (tb - ta)
            cv.setdefault(("grid", name), []).append((dx, v))
            cv_rows.append([name, "grid", "%.3g" % (dx * 1e3), "%.1f" % meta["wall_seconds"],
                            "%.4f" % v, "`%s`" % meta["command"]])
        for dx in cv_dx:
            sets = corner_sets(dx, 3.0, "50ms") + ["ep.stimuli=[{shape: set, set: %s}]" % face]
            s = R.run(SLAB, sets, keep=True)
            X, t = read_map(s["out"])
            R.drop(s)
            grid, h = lattice(X, t)
            ta, tb = trilinear(grid, h, np.array([pa, pb]))
            v = np.linalg.norm(pb - pa) / (tb - ta)
            cv.setdefault(("sph", name), []).append((dx, v))
            cv_rows.append([name, "SPH", "%.3g" % (dx * 1e3), "%.1f" % s["wall_seconds"],
                            "%.4f" % v, "`%s`" % s["command"]])

    # -- plot: error against wall time
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    w = [r["s"]["wall_seconds"] for r in res]
    ax[0].loglog(w, [1e3 * r["l2"] for r in res], "o-", label="L2, tensor, support 3 spacings")
    ax[0].loglog(w, [1e3 * r["mx"] for r in res], "^--", label="max, tensor, support 3 spacings")
    wp = [r["s"]["wall_seconds"] for r in pos]
    ax[0].loglog(wp, [1e3 * r["l2"] for r in pos], "D-", label="L2, positive, support 2 spacings")
    ax[0].loglog(wp, [1e3 * r["mx"] for r in pos], "v--", label="max, positive, support 2 spacings")
    for dx in ks_dx:
        sel = [r for r in ks if abs(r["dx"] - dx) < 1e-12]
        ax[0].loglog([r["s"]["wall_seconds"] for r in sel], [1e3 * r["l2"] for r in sel], "s:",
                     label="L2, %.3g mm, support %s spacings" %
                     (dx * 1e3, "/".join("%g" % r["ratio"] for r in sel)))
    ax[0].set_xlabel("wall time (s, %d threads)" % threads)
    ax[0].set_ylabel("activation time error (ms)")
    ax[0].set_title("EP slab: SPH against the %.3g mm grid" % (href[0] * 1e3))
    for sel, name, mk in ((res, "tensor 3", "o"), (pos, "positive 2", "D")):
        ax[1].loglog([r["dx"] * 1e3 for r in sel], [1e3 * r["l2"] for r in sel], mk + "-",
                     label="SPH L2, %s" % name)
        ax[1].loglog([r["dx"] * 1e3 for r in sel],
                     [1e3 * abs(r["p8"] - ref[-1, -1, -1]) for r in sel], mk + ":",
                     label="SPH |p8 error|, %s" % name)
    gd = [h[0] * 1e3 for _, h, _ in grids[:-1]]
    ax[1].loglog(gd, [abs(p - gp8[-1]) for p in gp8[:-1]], "s--",
                 label="grid |p8 - finest grid|")
    ax[1].set_xlabel("spacing (mm)")
    ax[1].set_ylabel("ms")
    ax[1].set_title("EP slab: error against spacing")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "ep_slab_error_vs_time.png"), dpi=110)
    plt.close(fig)

    # -- the LV and the scar
    print("EP: ventricle", flush=True)
    lv_end = "60ms" if quick else "300ms"
    lv_sets = ["time.end=%s" % lv_end, "output.fields=[X, activation_time]"]
    if quick:
        lv_sets.append("geometry.resolution=3mm")
        lv_sets.append("sph.support_radius=7mm")
    s = R.run(LV, lv_sets, keep=True)
    X, t = read_map(s["out"])
    R.drop(s)
    z = X[:, 2]
    bands = np.linspace(z.min(), z.max(), 11)
    prof = []
    for k in range(10):
        m = (z >= bands[k]) & (z <= bands[k + 1]) & (t >= 0)
        prof.append((0.5 * (bands[k] + bands[k + 1]), np.mean(t[m]) if m.any() else np.nan,
                     np.min(t[m]) if m.any() else np.nan, np.max(t[m]) if m.any() else np.nan))
    lv = s
    scar_end = "0.3s" if quick else "1.6s"
    scar_cases = [("zero-conductivity scar, grey zone x 0.1, tau_close x 0.5", []),
                  ("no pathology", ["ep.regions=[]"]),
                  ("grey zone with a normal action potential", ["ep.regions.0.tau_close_scale=1"]),
                  ("a scar that conducts (x 0.1)", ["ep.regions.1.scale=0.1"])]
    scar_rows = []
    for label, sets in scar_cases:
        extra = ["time.end=%s" % scar_end]
        if quick:
            extra += ["geometry.resolution=3mm", "sph.support_radius=7mm"]
        s = R.run(SCAR, sets + extra)
        m = s["metrics"]
        scar_rows.append([label, "%.1f" % (1e3 * m["ep.activation_latest"]), int(m["ep.not_activated"]),
                          int(m["ep.reactivations"]),
                          "%.1f" % (1e3 * m["ep.first_reactivation"]) if m["ep.first_reactivation"] >= 0
                          else "none", "%.1f" % s["wall_seconds"], "`%s`" % s["command"]])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([1e3 * p[0] for p in prof], [1e3 * p[1] for p in prof], "o-", label="mean")
    ax.fill_between([1e3 * p[0] for p in prof], [1e3 * p[2] for p in prof],
                    [1e3 * p[3] for p in prof], alpha=0.25, label="min to max")
    ax.set_xlabel("height z (mm): apex at the left, base at the right")
    ax.set_ylabel("activation time (ms)")
    ax.set_title("ep_lv: activation from the apex to the base")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "ep_lv_activation.png"), dpi=110)
    plt.close(fig)

    # -- the text
    L.append("# Electrophysiology: Mitchell-Schaeffer, SPH against a finite-difference grid\n")
    L.append("`%s`: the slab of the N-version benchmark of Niederer et al. 2011 (20 x 7 x 3 mm, "
             "fibres along x, a 1.5 mm cube stimulated at the corner (0, 0, 0) for 2 ms at "
             "5/ms), here with the Mitchell-Schaeffer model at its standard parameters "
             "(MODEL.md section 3; d_f = 3e-4 m^2/s, ar = 0.16). The reference is "
             "`tools/ep_grid`, a separate finite-difference solver of the same equations (a "
             "7-point stencil on a vertex grid with mirror no-flux nodes, forward Euler at half "
             "its diffusion limit), which shares no code with the plug-in. SPH: the `pair` "
             "operator, the Wendland C2 kernel, the `split` scheme at its default step (cfl "
             "0.5), vertex lattices; the correction is named in each command: `tensor` (the "
             "moment correction, with a support of 3 spacings: the scene's default until issue "
             "10) or `positive` (minimal positive stencils, 2 spacings: the scene's default "
             "now).\n" % SLAB)
    L.append("## The reference's own convergence\n")
    L.append("The p8 column is the activation time of the far corner (20, 7, 3) mm; L2 and max "
             "compare the diagonal from (0, 0, 0) to p8 (41 points) with the finest grid.\n")
    L.append(table(["spacing (mm)", "nodes", "steps", "wall (s)", "p8 (ms)", "diagonal L2 (ms)",
                    "diagonal max (ms)", "command"], g_rows) + "\n")
    if len(gp8) >= 3:
        go = order_of_three([h[0] for _, h, _ in grids[:3]], gp8[:3])
        L.append("Observed order of the grid's p8 over its three coarsest spacings: %s; the two "
                 "finest differ by %.3f ms.\n" % ("%.2f" % go if go is not None else "not monotone",
                                                  abs(gp8[-1] - gp8[-2])))
    L.append("## SPH against the finest grid (%.3g mm)\n" % (href[0] * 1e3))
    L.append("L2 and max: every particle's activation time against the reference interpolated "
             "(trilinearly) at its position; diagonal: along the diagonal as above. Correction "
             "tensor, a support of 3 spacings (about 110 neighbours):\n")
    L.append(table(head, [fmt(r) for r in res]) + "\n")
    L.append("Observed order over the three finest spacings (least squares): L2 error %s, p8 "
             "error %s.\n" % ("%.2f" % order_l2 if order_l2 is not None else "n/a",
                              "%.2f" % order_p8 if order_p8 is not None else "n/a"))
    L.append("Correction positive, a support of 2 spacings (about 30 neighbours; the scene's "
             "default):\n")
    L.append(table(head, [fmt(r) for r in pos]) + "\n")
    wall_ratio = [b["s"]["wall_seconds"] / max(a["s"]["wall_seconds"], 1e-3) for a, b in zip(res, pos)]
    L.append("Observed order over the three finest spacings (least squares): L2 error %s, p8 "
             "error %s. At equal spacing the positive operator's run takes %.2f to %.2f times "
             "the tensor one's wall time (about 30 neighbours against 110, and a smaller "
             "stable step).\n" %
             ("%.2f" % pos_l2 if pos_l2 is not None else "n/a",
              "%.2f" % pos_p8 if pos_p8 is not None else "n/a", min(wall_ratio), max(wall_ratio)))
    L.append("## Kernel size (the design of the thesis' Table 5.1)\n")
    L.append("Several support radii at %s spacings, with the same columns.\n" %
             " and ".join("%.3g mm" % (d * 1e3) for d in ks_dx))
    L.append(table(head, [fmt(r) for r in ks]) + "\n")
    L.append("## The Hessian operator\n")
    L.append("`ep.operator=hessian` (the thesis' form) on the same lattices, support 3 spacings, "
             "with the Mueller viscosity kernel (the thesis' choice: its Laplacian is positive) "
             "and with Wendland C2, whose second derivative changes sign.\n")
    L.append(table(head, [fmt(r) for r in hs]) + "\n")
    L.append("## Random clouds\n")
    L.append("The same runs on uniform random clouds (`geometry.fill=random`, Shepard volumes, "
             "support 3 mean spacings). Here the operators are not consistent: the first "
             "moments of the pair weights do not vanish. From %.3g to %.3g mm the L2 error "
             "goes from %.2f to %.2f ms (on lattices: from %.2f to %.2f ms). Use lattice-like "
             "clouds for EP until a consistent operator for irregular clouds exists.\n" %
             (rnd[0]["dx"] * 1e3, rnd[-1]["dx"] * 1e3, 1e3 * rnd[0]["l2"], 1e3 * rnd[-1]["l2"],
              1e3 * lat_l2(rnd[0]["dx"]), 1e3 * lat_l2(rnd[-1]["dx"])))
    L.append(table(head, [fmt(r) for r in rnd]) + "\n")
    L.append("With `ep.correction=weights` (the least change of the symmetric weights that makes "
             "them exact for quadratic fields at every particle with a complete neighbourhood; "
             "`tests/plugins/test_ep.c` checks that on a random cloud), the same clouds:\n")
    L.append(table(head, [fmt(r) for r in rw]) + "\n")
    L.append("![EP slab: error against wall time](verification/ep_slab_error_vs_time.png)\n")
    L.append("## Conduction velocities\n")
    L.append("A planar stimulus on the face x = 0 (along the fibres) or y = 0 (across); the "
             "velocity is the distance over the activation-time difference between (5, 3.5, "
             "1.5) and (15, 3.5, 1.5) mm, or (10, 2, 1.5) and (10, 6, 1.5) mm (m/s).\n")
    L.append(table(["direction", "solver", "spacing (mm)", "wall (s)", "velocity (m/s)", "command"],
                   cv_rows) + "\n")
    for name in PLANAR:
        g = cv[("grid", name)]
        sp = cv[("sph", name)]
        L.append("- %s: the grid gives %s m/s; SPH %s m/s; the finest SPH is %.1f%% from the "
                 "finest grid.\n" % (name, ", ".join("%.4f" % v for _, v in g),
                                     ", ".join("%.4f" % v for _, v in sp),
                                     100 * (sp[-1][1] - g[-1][1]) / g[-1][1]))
    L.append("## The idealised ventricle\n")
    L.append("`%s` (the Land ellipsoid scaled by 2.5, rule-based helix fibres, an apex "
             "stimulus): %d particles, %.1f s wall, latest activation %.1f ms. Mean "
             "activation time by height, apex to base:\n" %
             (LV, lv["particles"], lv["wall_seconds"], 1e3 * lv["metrics"]["ep.activation_latest"]))
    L.append(table(["z (mm)", "mean (ms)", "min (ms)", "max (ms)"],
                   [["%.1f" % (1e3 * p[0]), "%.1f" % (1e3 * p[1]), "%.1f" % (1e3 * p[2]),
                     "%.1f" % (1e3 * p[3])] for p in prof]) + "\n")
    L.append("Command: `%s`.\n" % lv["command"])
    L.append("![LV activation against height](verification/ep_lv_activation.png)\n")
    L.append("`%s`: two beats at 0.8 s. A re-activation is an activation of a particle that "
             "had already activated since the latest stimulus pulse began.\n" % SCAR)
    L.append(table(["case", "latest first activation (ms)", "never activated", "re-activations",
                    "first re-activation (ms)", "wall (s)", "command"], scar_rows) + "\n")
    return "\n".join(L)
