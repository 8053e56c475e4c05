"""The cardiac elastodynamics benchmark of Arostica et al. 2025 (problem 1, the
monoventricle) for verify.py, with the benchmark's own conditions: the epicardium on springs
along the fixed reference normal, the base on springs in every component, the follower
pressure on the endocardium.

  * The boundary terms: the lumped particle sums of each term's force and moment for a rigid
    turn, an inflation and a slide, against their integrals on the exact surfaces.
  * Step 0B against the independent finite-element solution (tools/fem/elastodynamics.py,
    stored in docs/verification/fem_reference.json by the part `fem`): p1's turn about the
    long axis, p0's axial slide and the cavity volume, the particles at 10, 5 and 4 mm; the
    deformed meridians at 0.3 s. (A finer particle run, 5 layers at 2.5 mm, costs about an
    hour before the viscosity is implicit: the study is to be refined when it is.)
  * All six cases (steps 0A, 0B, 1 and the variants A, B, C) at 10, 5 and 4 mm: the curves of
    p0's and p1's displacements and of the volume, and each curve's extrema and their times.
    A run that stops on a numerical failure keeps what it wrote, and its row says where.
  * Step 1's time-step convergence at the scene's default resolution, and step 0B's through
    the turn.
The particle runs take hours; each one's record goes to docs/verification/elastodynamics_runs.json
(STORE) as it finishes, and a later study reuses it while the solver's sources are unchanged.
"""
import math
import os

import numpy as np

import verify_fem

CASES = [("step0a", "step 0A: active stress only"), ("step0b", "step 0B: pressure only"),
         ("step1", "step 1: active stress and pressure"),
         ("variant_a", "variant A: passive a's x 3, sigma0 = 200 kPa"),
         ("variant_b", "variant B: passive a's x 5, sigma0 = 100 kPa"),
         ("variant_c", "variant C: passive a's / 3, sigma0 = 200 kPa")]
RESOLUTIONS = ["10mm", "5mm", "4mm"]
FINEST_STEP1 = "2.5mm"  # step 1 only: 5 layers across the wall
TIMES_0B = [0.2, 0.25, 0.3, 0.35]


def scene(case):
    return "scenes/elastodynamics_%s.yaml" % case


# ---- the particle runs, stored ----------------------------------------------------------
# The six cases take hours: each run's record (its summary, the series the report reads and,
# for step 0B, what its figures need) goes to STORE as soon as it finishes, and a later
# study reuses every record whose command and solver sources (git) match.

STORE = "elastodynamics_runs.json"
SERIES = ["time"] + ["%s.x.%s" % (p, c) for p in ("p0", "p1") for c in "xyz"] + ["lv.volume"]


def rounded(values, digits=7):
    return [float("%.*g" % (digits, v)) for v in values]


def snapshot(h5path, t_show):
    """The deformed (x, r) meridian at the output nearest t_show, with the surfaces marked."""
    import h5py
    with h5py.File(h5path, "r") as f:
        X = f["static/X"][()]
        endo, epi = f["sets/endo/index"][()], f["sets/epi/index"][()]
        steps = sorted(f["steps"].keys(), key=lambda k: f["steps"][k].attrs["time"])
        best = min(steps, key=lambda k: abs(f["steps"][k].attrs["time"] - t_show))
        x = f["steps"][best]["x"][()]
        tt = float(f["steps"][best].attrs["time"])
    r, r0 = np.hypot(x[:, 1], x[:, 2]), np.hypot(X[:, 1], X[:, 2])
    return {"time": tt, "x": rounded(x[:, 0], 5), "r": rounded(r, 5),
            "endo": endo.tolist(), "epi": epi.tolist(),
            "X_epi": rounded(X[epi, 0], 5), "R_epi": rounded(r0[epi], 5)}


def surface_sets(h5path):
    """The reference positions, normals and areas of the cloud's epi, endo and base sets."""
    import h5py
    with h5py.File(h5path, "r") as f:
        X = f["static/X"][()]
        return {k: {"X": [rounded(p) for p in X[f["sets/%s/index" % k][()]]],
                    "N": [rounded(n) for n in f["sets/%s/normal" % k][()]],
                    "A": rounded(f["sets/%s/area" % k][()])} for k in ("epi", "endo", "base")}


def case_run(R, records, path, case, sets, meridian=False, surfaces=False):
    """The record of one run: the stored one of this command and solver, else a fresh run,
    added to the store at once. A run that stops on a numerical failure is a record too."""
    command = R.command(scene(case), sets)
    for r in records:
        if r["command"] == command and r.get("solver") == R.version:
            print("  %s  (stored, %s)" % (command, STORE), flush=True)
            R.reused_minutes += r["wall_seconds"] / 60
            return r
    s = R.run(scene(case), sets, keep=True, allow_fail=True)
    out = s.pop("out")
    s["solver"] = R.version
    s["series"] = {h: rounded(v) for h, v in
                   verify_fem.read_csv(os.path.join(out, "series.csv")).items() if h in SERIES}
    if meridian:
        s["meridian"] = snapshot(os.path.join(out, "run.h5"), 0.3)
    if surfaces:
        s["surfaces"] = surface_sets(os.path.join(out, "run.h5"))
    R.drop(dict(out=out))
    records[:] = [r for r in records if r["command"] != command] + [s]
    verify_fem.save(path, records)
    return s


def curves(series, fem=False):
    """Time, p0's and p1's displacements (mm, 3 x n each) and the volume (mL)."""
    t = np.asarray(series["time"])
    u = {}
    for probe, ref in (("p0", (25.0, 30.0, 0.0)), ("p1", (0.0, 30.0, 0.0))):
        if fem:
            u[probe] = np.array([np.asarray(series["%s.u.%s" % (probe, c)]) * 1e3 for c in "xyz"])
        else:
            u[probe] = np.array([np.asarray(series["%s.x.%s" % (probe, c)]) * 1e3 - ref[k]
                                 for k, c in enumerate("xyz")])
    return t, u["p0"], u["p1"], np.asarray(series["volume" if fem else "lv.volume"]) * 1e6


def turn(u1):
    """p1's turn about the long axis (degrees): its angle in the (y, z) plane from (30, 0) mm."""
    return np.degrees(np.unwrap(np.arctan2(u1[2], 30.0 + u1[1])))


def at(t, y, tk):
    return float(np.interp(tk, t, y)) if t[-1] >= tk - 1e-9 else None


# ---- the boundary terms against the exact surfaces ------------------------------------

MU_ENDO, MU_EPI = -math.acos(5 / 17), -math.acos(5 / 20)


def exact_surface(rs, rl, umax, n=300, m=256):
    g, w = np.polynomial.legendre.leggauss(n)
    u = -math.pi + (umax + math.pi) * (g + 1) / 2
    wu = w * (umax + math.pi) / 2
    v = np.linspace(-math.pi, math.pi, m, endpoint=False)
    U, V = np.meshgrid(u, v, indexing="ij")
    W = np.outer(wu, np.full(m, 2 * math.pi / m))
    P = np.stack([rl * np.cos(U), rs * np.sin(U) * np.cos(V), rs * np.sin(U) * np.sin(V)], -1)
    Pu = np.stack([-rl * np.sin(U), rs * np.cos(U) * np.cos(V), rs * np.cos(U) * np.sin(V)], -1)
    Pv = np.stack([0 * U, -rs * np.sin(U) * np.sin(V), rs * np.sin(U) * np.cos(V)], -1)
    n_ = np.cross(Pv, Pu)  # outward of the spheroid (sin u < 0)
    dA = np.linalg.norm(n_, axis=-1)
    return P.reshape(-1, 3), (n_ / dA[..., None]).reshape(-1, 3), (dA * W).reshape(-1)


def exact_base(n=200, m=256):
    """The ruled base: the segment between the two rims, revolved; normal towards +x."""
    g, w = np.polynomial.legendre.leggauss(n)
    s, ws = (g + 1) / 2, w / 2
    a0, r0 = 90e-3 * math.cos(MU_ENDO), 25e-3 * abs(math.sin(MU_ENDO))
    a1, r1 = 97e-3 * math.cos(MU_EPI), 35e-3 * abs(math.sin(MU_EPI))
    v = np.linspace(-math.pi, math.pi, m, endpoint=False)
    S, V = np.meshgrid(s, v, indexing="ij")
    a, r = a0 + (a1 - a0) * S, r0 + (r1 - r0) * S
    P = np.stack([a, r * np.cos(V), r * np.sin(V)], -1)
    L = math.hypot(a1 - a0, r1 - r0)
    nx, nr = (r1 - r0) / L, -(a1 - a0) / L
    N = np.stack([np.full_like(a, nx), nr * np.cos(V), nr * np.sin(V)], -1)
    dA = L * r * np.outer(ws, np.full(m, 2 * math.pi / m))
    return P.reshape(-1, 3), N.reshape(-1, 3), dA.reshape(-1)


def term_forces(kind, X, N, A, F, c):
    """The resultant force and moment about the origin of one term for the affine motion
    x = F X + c (unit alpha, p), and their scales: the sums of the magnitudes."""
    x = X @ F.T + c
    u = x - X
    if kind == "normal Robin":
        f = -(np.sum(u * N, 1) * A)[:, None] * N
    elif kind == "Robin":
        f = -u * A[:, None]
    else:  # the follower pressure, -p J F^-T N A
        cof = np.linalg.det(F) * np.linalg.inv(F).T
        f = -(N @ cof.T) * A[:, None]
    m = np.cross(x, f)
    return f.sum(0), m.sum(0), np.linalg.norm(f, axis=1).sum(), np.linalg.norm(m, axis=1).sum()


def boundary_checks(surfaces, table):
    sets = {k: (np.array(v["X"]), np.array(v["N"]), np.array(v["A"]))
            for k, v in surfaces.items()}
    exact = {"epi": exact_surface(35e-3, 97e-3, MU_EPI), "base": exact_base()}
    P, N, A = exact_surface(25e-3, 90e-3, MU_ENDO)
    exact["endo"] = (P, -N, A)  # out of the tissue, into the cavity
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    motions = [("turn of 30 deg about x", np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
                np.zeros(3)),
               ("inflation diag(1.05, 1.1, 1.1)", np.diag([1.05, 1.1, 1.1]), np.zeros(3)),
               ("slide of -10 mm along x", np.eye(3), np.array([-0.01, 0, 0]))]
    terms = [("epi", "normal Robin"), ("base", "Robin"), ("endo", "pressure")]
    rows, worst = [], 0.0
    for name, F, c0 in motions:
        for where, kind in terms:
            fs, ms, _, _ = term_forces(kind, *sets[where], F, c0)
            fe, me, fscale, mscale = term_forces(kind, *exact[where], F, c0)
            cells = []
            for got, want, scale in ((fs, fe, fscale), (ms, me, mscale)):
                # against the exact resultant; where it vanishes by symmetry, against what the
                # term carries (the sum of its forces' or moments' magnitudes)
                if np.linalg.norm(want) > 1e-9 * scale:
                    e = np.linalg.norm(got - want) / np.linalg.norm(want)
                    cells.append("%.2f%%" % (100 * e))
                else:
                    e = np.linalg.norm(got - want) / scale
                    cells.append("%.1e of the scale" % e)
                worst = max(worst, e)
            rows.append([name, "%s on %s" % (kind, where),
                         "(%.5g, %.3g, %.3g)" % tuple(fs), "(%.5g, %.3g, %.3g)" % tuple(fe),
                         cells[0], "(%.4g, %.3g, %.3g)" % tuple(ms),
                         "(%.4g, %.3g, %.3g)" % tuple(me), cells[1]])
    return table(["motion", "term", "force, particles (N)", "force, exact (N)", "difference",
                  "moment, particles (N m)", "moment, exact (N m)", "difference"], rows), worst


# ---- step 0B against the finite elements ------------------------------------------------

def meridians(runs, path, plt):
    """The deformed (x, r) meridian of each run (label, snapshot()): the particles, the
    surfaces marked, the reference epicardium in grey."""
    fig, axs = plt.subplots(len(runs), 1, figsize=(9, 2.6 * len(runs)), sharex=True)
    for ax, (label, m) in zip(np.atleast_1d(axs), runs):
        x, r = np.array(m["x"]) * 1e3, np.array(m["r"]) * 1e3
        endo, epi = m["endo"], m["epi"]
        ax.scatter(x, r, s=1, c="0.7")
        ax.scatter(x[endo], r[endo], s=2, c="tab:red", label="endocardium")
        ax.scatter(x[epi], r[epi], s=2, c="tab:blue", label="epicardium")
        ax.scatter(np.array(m["X_epi"]) * 1e3, np.array(m["R_epi"]) * 1e3, s=0.5, c="k",
                   alpha=0.3, label="epicardium, reference")
        ax.set_title("%s, t = %.2f s" % (label, m["time"]), fontsize=9)
        ax.set_ylabel("r (mm)")
        ax.set_aspect("equal")
        ax.set_xlim(-140, 45)
        ax.set_ylim(0, 50)
    np.atleast_1d(axs)[-1].set_xlabel("x, along the long axis (mm)")
    np.atleast_1d(axs)[0].legend(fontsize=7, loc="lower right", markerscale=3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def turn_onset(t, th, deg=5):
    """The first time p1's turn th (degrees) passes deg, or None."""
    past = np.abs(th) > deg
    return t[np.argmax(past)] if np.any(past) else None


def step0b_table(entries, table):
    """entries: (label, particles or dofs, wall s, t, u0, u1, V, note)."""
    rows = []
    for label, size, wall, t, u0, u1, V, note in entries:
        th = turn(u1)
        cells = []
        for tk in TIMES_0B:
            a, b, c = at(t, th, tk), at(t, u0[0], tk), at(t, V, tk)
            cells.append("-" if a is None else "%.1f / %.1f / %.1f" % (a, b, c))
        onset = turn_onset(t, th)
        rows.append([label, size, "%.0f" % wall] + cells +
                    ["-" if onset is None else "%.3f" % onset, note])
    return table(["run", "particles / dofs", "wall (s)"] + ["t = %g s" % tk for tk in TIMES_0B] +
                 ["turn passes 5 deg (s)", "command or note"], rows)


def slide_analysis(runs0b, fem0b, ref, worst):
    """Why the slide depends on the epicardial normal, with the stored numbers (fem0b: the
    finite-element runs, each with its "curves")."""
    tor = {round(s["h"] * 1e4): s["torsion"] for s in (ref or {}).get("torsion", [])}
    base = tor[min(tor)]["base"] if tor else None  # the finest mesh's
    facet5 = tor.get(50, {}).get("epi_facet")  # at 5 mm
    L = ["The turn is a loss of torsional stability. Springs along the fixed reference "
         "normal, pre-tensioned by the pressure they carry, lose length when the ventricle "
         "turns about its axis (by r N_r (1 - cos theta)): they lower the torsional "
         "stiffness by a term of the order of 2 p V_epi (about 11 N m/rad at 16 kPa), and "
         "once the pressure passes a few hundred Pa only the base's springs resist the turn"
         + (" (%.2f N m/rad, the part `fem`)" % base if base else "") + ". As the turn "
         "shortens the springs, they also carry less of the pressure's axial resultant, and "
         "the ventricle slides towards the apex. A finite-element mesh's flat facets add a "
         "resistance of their own, alpha_epi int ((e_x x X).N_h)^2 dA, which falls as h^2"
         + (" (%.2f N m/rad at 5 mm, the part `fem`)" % facet5 if facet5 else "") +
         "; the exact ellipsoid's normals, which the continuum problem and the particles "
         "have (tests/plugins/test_bc.c), add none."]
    # under refinement, before and after the turn: the particles (coarse to fine) against
    # the finite elements with exact normals (coarse to fine)
    exact = [("%g mm" % (f["h"] * 1e3), f["curves"])
             for f in sorted(fem0b, key=lambda f: -f["h"])
             if f["epi_normal"] == "exact" and f["formulation"] == "displacement"]
    grows = False  # the exact-normal finite elements' slide at 0.3 s, larger on finer meshes
    for tk in (0.25, 0.3):
        sph = [(res, at(s["curves"][0], s["curves"][1][0], tk)) for res, s in runs0b]
        sph = [(res, v) for res, v in sph if v is not None]
        fem = [(h, at(c[0], c[1][0], tk)) for h, c in exact]
        fem = [(h, v) for h, v in fem if v is not None]
        if tk == 0.3 and len(fem) >= 2:
            grows = all(abs(b[1]) > abs(a[1]) for a, b in zip(fem, fem[1:]))
        if len(sph) < 2 or len(fem) < 1:
            continue
        L.append(" At %g s, p0's axial displacement under refinement is %s for the particles, "
                 "%s for the exact-normal finite elements" %
                 (tk, ", ".join("%.1f mm at %s" % (v, r) for r, v in sph),
                  ", ".join("%.1f mm at %s" % (v, h) for h, v in fem)))
        gap = abs(sph[-1][1] - fem[-1][1])
        monotone = all(abs(b[1]) < abs(a[1]) for a, b in zip(sph, sph[1:])) or \
            all(abs(b[1]) > abs(a[1]) for a, b in zip(sph, sph[1:]))
        L.append(": the finest of each differ by %.1f mm (%.0f%% of the finite elements')%s." %
                 (gap, 100 * gap / max(abs(fem[-1][1]), 1e-9),
                  "" if len(sph) < 3 else ", and the particles' series is %s" %
                  ("monotone" if monotone else "not monotone (not converged)")))
    text, shrinks = facet_against_exact(fem0b, tor)
    L.append(text)
    L.append(" Each boundary term's resultant force and moment agree with their integrals on "
             "the exact surfaces within %.1f%% (the section above)%s." %
             (100 * worst, ": the particles' boundary terms do not cause the slide" if worst < 0.05
              else ""))
    if shrinks:
        L.append(" On every mesh where both are stored, the facets' resistance delays or stops "
                 "the turn and the slide at 0.3 s shrinks with it; that resistance falls as "
                 "h^2%s. A finite-element code's smaller slide can thus come from its flat "
                 "facets. That this is why the paper's codes slide less is a hypothesis about "
                 "their meshes, which this repository does not hold." %
                 (", and the exact-normal finite elements slide further as their mesh is "
                  "refined" if grows else ""))
    else:
        L.append(" That the flat facets' resistance makes finite-element codes slide less than "
                 "the continuum problem does is a hypothesis about the paper's codes, whose "
                 "meshes this repository does not hold.")
    return "".join(L) + "\n"


def facet_against_exact(fem0b, tor, tk=0.3):
    """The finite elements on one mesh with the facets' normals and with the exact ones: what
    the facets' spurious resistance to the turn does to the turn and the slide. Returns the
    text, and whether the facets' slide is below half the exact normals' on every such mesh."""
    pairs, ratios = {}, []
    for f in fem0b:
        if f["formulation"] == "displacement":
            pairs.setdefault(f["h"], {})[f["epi_normal"]] = f["curves"]
    L = []
    for h in sorted(pairs, reverse=True):
        if set(pairs[h]) < {"facet", "exact"}:
            continue
        got, onset = {}, {}
        for n in ("facet", "exact"):
            t, u0, u1, _ = pairs[h][n]
            th = np.abs(turn(u1))
            got[n] = (at(t, th, tk), at(t, u0[0], tk))
            onset[n] = turn_onset(t, th)
        if None in got["facet"] + got["exact"]:
            continue
        k = tor.get(round(h * 1e4), {}).get("epi_facet")
        (tf, sf), (te, se) = got["facet"], got["exact"]
        ratios.append(sf / se)
        if tf < 0.25 * te:
            what = "the facets' resistance stops the turn, and with it the slide"
        else:
            what = "the facets' resistance does not stop the turn%s, and the slide is %.0f%% " \
                "of the exact normals'" % (
                    "" if None in onset.values() else
                    " but delays it (it passes 5 deg at %.3f s, against %.3f s)" %
                    (onset["facet"], onset["exact"]), 100 * sf / se)
        L.append(" On the %g mm mesh%s, the finite elements with the facets' normals turn p1 by "
                 "%.1f deg and move p0 by %.1f mm at %g s, against %.1f deg and %.1f mm with "
                 "the exact normals: %s." %
                 (h * 1e3, "" if k is None else " (the facets resist the turn with %.2f N m/rad)"
                  % k, tf, sf, tk, te, se, what))
    return "".join(L), bool(ratios) and all(r < 0.5 for r in ratios)


# ---- the six cases ----------------------------------------------------------------------

def extrema(t, y, fmt="%.2f"):
    i, j = int(np.argmin(y)), int(np.argmax(y))
    return (fmt + " (%.3f) / " + fmt + " (%.3f)") % (y[i], t[i], y[j], t[j])


def case_figure(case, label, runs, fem, path, plt):
    """p0's and p1's displacements and the volume: colour for the component, line style for
    the resolution, broad pale lines for the finite elements; one legend under the axes."""
    from matplotlib.lines import Line2D
    fig, ax = plt.subplots(1, 3, figsize=(13, 4.2))
    styles = {"10mm": ":", "5mm": "--", "4mm": "-.", "2.5mm": "-"}
    colours = ("tab:blue", "tab:orange", "tab:green")
    keys = []
    for res, s in runs:
        t, u0, u1, V = s["curves"]
        ls = styles.get(res, "-")
        for c in range(3):
            ax[0].plot(t, u0[c], ls, color=colours[c])
            ax[1].plot(t, u1[c], ls, color=colours[c])
        ax[2].plot(t, V, ls, color="k")
        keys.append(Line2D([], [], ls=ls, color="k", label="particles, %s" % res))
    for k, (name, (t, u0, u1, V)) in enumerate(fem):
        ls = ("-", "-.", ":", "--", (0, (3, 1, 1, 1, 1, 1)))[k % 5]
        for c in range(3):
            ax[0].plot(t, u0[c], ls, color=colours[c], alpha=0.35, lw=3)
            ax[1].plot(t, u1[c], ls, color=colours[c], alpha=0.35, lw=3)
        ax[2].plot(t, V, ls, color="k", alpha=0.35, lw=3)
        keys.append(Line2D([], [], ls=ls, color="k", alpha=0.35, lw=3, label=name))
    keys += [Line2D([], [], color=c, label="%s component" % x) for c, x in zip(colours, "xyz")]
    for k, what in enumerate(("displacement of p0 (mm)", "displacement of p1 (mm)",
                              "cavity volume (mL)")):
        ax[k].set_title("%s: %s" % (label.split(":")[0], what), fontsize=9)
        ax[k].set_xlabel("t (s)")
    fig.legend(handles=keys, loc="lower center", ncol=min(len(keys), 4), fontsize=7,
               frameon=False)
    fig.tight_layout(rect=(0, 0.06 * (1 + (len(keys) - 1) // 4), 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def tiny(d, unit):
    """The largest difference between two curves, in mm or mL, to a thousandth."""
    return "at most %.3f %s" % (d, unit) if d >= 5e-4 else "less than 0.001 %s" % unit


def curve_difference(a, b):
    """The largest distance over the common times between two runs' p0, p1 (mm) and V (mL)."""
    ta, u0a, u1a, Va = a
    tb, u0b, u1b, Vb = b
    t = ta[ta <= min(ta[-1], tb[-1]) + 1e-12]
    d = []
    for ua, ub in ((u0a, u0b), (u1a, u1b)):
        diff = [np.interp(t, tb, ub[c]) - np.interp(t, ta, ua[c]) for c in range(3)]
        d.append(float(np.max(np.sqrt(sum(x ** 2 for x in diff)))))
    d.append(float(np.max(np.abs(np.interp(t, tb, Vb) - np.interp(t, ta, Va)))))
    return d, t[-1]


def study(R, quick, figdir, plt, table):
    resolutions = ["10mm"] if quick else RESOLUTIONS
    extra = ["time.end=40ms"] if quick else []
    ref = verify_fem.load(figdir)
    fem0b = [s for s in (ref or {}).get("elastodynamics", []) if s["case"] == "step0b"]

    path = os.path.join(figdir, STORE)
    records = verify_fem.stored(path) or \
        ([] if quick else verify_fem.stored(os.path.join(verify_fem.ROOT, "docs", "verification",
                                                          STORE)))
    # every case at every resolution, coarse to fine, and steps 1 and 0B (through the turn)
    # at half the step on the default resolution before the finest (each record stored as
    # it finishes)
    default = "10mm" if quick else "5mm"
    six = {case: [] for case, _ in CASES}
    half = half0b = None
    for res in resolutions:
        for case, _ in CASES:
            s = case_run(R, records, path, case, ["geometry.resolution=" + res] + extra,
                         meridian=case == "step0b" and not quick,
                         surfaces=case == "step0b" and res == default)
            six[case].append((res, dict(s, curves=curves(s["series"]))))
        if res == default:
            s = case_run(R, records, path, "step1",
                         ["geometry.resolution=" + default, "mech.cfl=0.5"] + extra)
            half = dict(s, curves=curves(s["series"]))
            s = case_run(R, records, path, "step0b", ["geometry.resolution=" + default,
                                                      "mech.cfl=0.5"] +
                         (extra if quick else ["time.end=0.35s"]))
            half0b = dict(s, curves=curves(s["series"]))
    # step 1 alone once more at 5 layers across the wall, the finest run of the study
    if not quick:
        s = case_run(R, records, path, "step1", ["geometry.resolution=" + FINEST_STEP1])
        six["step1"].append((FINEST_STEP1, dict(s, curves=curves(s["series"]))))
    runs0b = list(six["step0b"])

    L = ["# Mechanics: the cardiac elastodynamics benchmark\n",
         "Arostica et al. 2025 (Comput. Methods Appl. Mech. Engrg. 435, 117485), problem 1, the "
         "monoventricle, 0 to 1 s: `scenes/elastodynamics_*.yaml` (`elastodynamics_step1.yaml` "
         "documents the geometry, fibres, material and drivers), with the benchmark's own "
         "conditions: on the epicardium springs and dashpots along the fixed reference normal, "
         "t = -(alpha u.N + beta v.N) N (`bc/robin`, `components: normal`); on the base in "
         "every component (`bc/robin`); the follower pressure of the cavity on the "
         "endocardium. The resolution gives the particle layers across the 10 mm wall: 2 at "
         "10 mm, 3 at 5 mm, 4 at 4 mm, and 5 at 2.5 mm (step 1 only: the study's finest run). p0 = (25, 30, 0) mm and p1 = (0, 30, 0) mm "
         "are sampled at those material points (`sample: mls`). The paper's curves are not in "
         "this repository; the features below are what anyone holding it can check: p1's "
         "turn about the long axis, p0's axial slide, the largest and smallest volume and "
         "their times. Each particle run's record (its summary, series and the figures' "
         "data) is kept in `docs/verification/%s` as it finishes; a later study reuses "
         "the records whose command and solver sources match (their `solver` field: the last "
         "commit that changed kernel/, plugins/, scenes/ or CMakeLists.txt, with a digest of "
         "any uncommitted change), so that the study can span several sittings. Its wall "
         "times are each run's own.\n" % STORE]

    # the boundary terms, on the cloud of the default resolution
    bt, worst = boundary_checks([s for res, s in runs0b if res == default][0]["surfaces"],
                                table)
    L += ["## The boundary terms\n",
          "Each term's resultant force and moment about the origin as the particles sum it "
          "(the reference normals and areas of the %s cloud, at unit alpha and p), against its "
          "integral on the exact surfaces (Gauss quadrature of the spheroids and of the ruled "
          "base), for three affine motions, under which the particles' F is exact. The "
          "differences are relative to the exact resultant or, where it vanishes by symmetry, "
          "to the sum of the magnitudes of the term's forces (or moments); the largest is "
          "%.2f%%.\n" % (default, 100 * worst), bt, ""]

    # step 0B against the finite elements
    entries, shapes = [], []
    for res, s in runs0b:
        note = "`%s`" % s["command"]
        if s["status"] != "ok":
            note += " (stopped at %.3f s)" % s["simulated_time"]
        entries.append(("particles, %s" % res, s["particles"], s["wall_seconds"]) +
                       tuple(s["curves"]) + (note,))
        if "meridian" in s:
            shapes.append(("particles, %s" % res, s["meridian"]))
    fem_curves = []
    for f in fem0b:
        c = f["curves"] = curves(f["series"], fem=True)  # read once, for every use below
        name = "FEM P%d %s, %s normals, %g mm" % (f["degree"], f["formulation"],
                                                  f["epi_normal"], f["h"] * 1e3)
        fem_curves.append((name, c))
        entries.append((name, f["dofs"], f["wall_seconds"]) +
                       tuple(c) + ("`%s`" % f["command"],))
    if shapes:
        meridians(shapes, os.path.join(figdir, "elastodynamics_step0b_meridians.png"), plt)
    L += ["## Step 0B: the turn and the slide, against finite elements\n",
          "p1's turn about the long axis (degrees) / p0's axial displacement (mm) / the "
          "cavity volume (mL). The finite elements (`tools/fem/elastodynamics.py`, P2, with "
          "the epicardial springs along the flat facets' normals or along the exact "
          "ellipsoid's) are read from `docs/verification/%s` (the part `fem`). The turn's "
          "direction is not robust (the finite elements turn one way on one mesh and the "
          "other way on another): compare its size.\n" % verify_fem.JSON,
          step0b_table(entries, table), ""]
    full0b = [s for res, s in runs0b if res == default][0]
    (d0, d1, dv), t_end = curve_difference(full0b["curves"], half0b["curves"])
    _, u0, u1, _ = full0b["curves"]
    small = max(d0 / np.max(np.linalg.norm(u0, axis=0)),
                d1 / np.max(np.linalg.norm(u1, axis=0))) < 0.01
    L += ["Half the step (`%s`, %.0f s) moves p0 by %s, p1 by %s and the "
          "volume by %s up to %.3f s: %s.\n" %
          (half0b["command"], half0b["wall_seconds"], tiny(d0, "mm"), tiny(d1, "mm"),
           tiny(dv, "mL"), t_end,
           "less than 1% of the largest displacements, so the turn and the slide are not an "
           "artefact of the time step" if small else "1% of the largest displacements or "
           "more, so the time step matters here"),
          slide_analysis(runs0b, fem0b, ref, worst)]
    if shapes:
        L += ["![Step 0B: the deformed meridians](verification/"
              "elastodynamics_step0b_meridians.png)\n"]

    # the six cases
    L += ["## The six cases\n",
          "Each case at %s. Extrema: min (time) / max (time) of each curve, in mm, degrees, "
          "mL and s (p0 x is the axial slide; p1's turn is its angle about the long axis from "
          "its reference position); `stopped` where a run ended on a numerical failure (its "
          "curves end there).\n" % (", ".join(resolutions) +
                                     ("" if quick else ", and step 1 also at " + FINEST_STEP1))]
    for case, label in CASES:
        rows = []
        for res, s in six[case]:
            t, u0, u1, V = s["curves"]
            status = "ok" if s["status"] == "ok" else \
                "stopped at %.3f s: %s" % (s["simulated_time"],
                                          s["error"].split("): ", 1)[-1].split(" at particle")[0])
            rows.append([res, s["particles"], "%.0f" % s["wall_seconds"]] +
                        [extrema(t, u0[c]) for c in range(3)] +
                        [extrema(t, u1[c]) for c in range(3)] +
                        [extrema(t, turn(u1), "%.1f"), extrema(t, V), status,
                         "`%s`" % s["command"]])
        png = "elastodynamics_%s.png" % case
        case_figure(case, label, six[case], fem_curves if case == "step0b" else [],
                    os.path.join(figdir, png), plt)
        L += ["### %s\n" % (label[0].upper() + label[1:]),
              table(["resolution", "particles", "wall (s)", "p0 x", "p0 y", "p0 z", "p1 x",
                     "p1 y", "p1 z", "p1's turn (deg)", "volume", "status", "command"], rows),
              "",
              "![%s](verification/%s)\n" % (label, png)]

    # step 1: the time step, and the default against the finest
    full = [s for res, s in six["step1"] if res == default][0]
    (d0, d1, dv), t_end = curve_difference(full["curves"], half["curves"])
    finest = six["step1"][-1][1]
    (f0, f1, fv), f_end = curve_difference(finest["curves"], full["curves"])
    # the target: the default within 2% of the finest, each curve's difference relative to
    # the finest curve's largest excursion (|u| of a probe, V's range)
    _, fu0, fu1, fV = finest["curves"]
    scales = [float(np.max(np.linalg.norm(u, axis=0))) for u in (fu0, fu1)] + \
        [float(np.ptp(fV))]
    rel = [100 * d / sc for d, sc in zip((f0, f1, fv), scales)]
    met = full["wall_seconds"] < 600 and max(rel) <= 2
    L += ["## Step 1: the time step and the default resolution\n",
          "Half the step (`mech.cfl=0.5`, `%s`) moves p0 by %s, p1 by %s and "
          "the volume by %s up to %.3f s. The scene's default (%s) took %.0f s on %d "
          "threads; it differs from the finest run here (%s) by up to %.2f mm (p0), %.2f mm "
          "(p1) and %.2f mL up to %.3f s: %.1f%%, %.1f%% and %.1f%% of the finest curves' "
          "largest |u| and volume range.\n" %
          (half["command"], tiny(d0, "mm"), tiny(d1, "mm"), tiny(dv, "mL"), t_end, default,
           full["wall_seconds"], R.threads,
           six["step1"][-1][0], f0, f1, fv, f_end, rel[0], rel[1], rel[2])]
    if not quick:
        # the two finest runs against each other: is the finest itself converged?
        prev_res, prev = six["step1"][-2]
        (p0d, p1d, pvd), _ = curve_difference(finest["curves"], prev["curves"])
        prel = [100 * d / sc for d, sc in zip((p0d, p1d, pvd), scales)]
        L += ["The target of a default that finishes in under 10 minutes on 2 threads within "
              "2%% of the finest run %s. The two finest runs differ from each other by up to "
              "%.2f mm (p0), %.2f mm (p1) and %.2f mL (%s against %s: %.1f%%, %.1f%% and "
              "%.1f%%), so the finest run is not a converged reference yet either; it took "
              "%.0f s. What sets the step in systole is the wave limit of the particle at the "
              "endocardial apex, on the long axis, which the pressure and the active stress "
              "stretch along the fibre and the sheet until the Holzapfel-Ogden law's "
              "exponential terms make it tens of times stiffer than at rest "
              "(`tools/wave_limit.py`; docs/BENCHMARKS.md, \"The wave limit's estimate\").\n" %
              ("holds" if met else "does not hold", p0d, p1d, pvd, prev_res,
               six["step1"][-1][0], prel[0], prel[1], prel[2], finest["wall_seconds"])]
    return "\n".join(L) + "\n"
