"""The uniform-random-cloud part of docs/VERIFICATION.md (called by verify.py): issue 23, part 4.

The thin-front slab of verify_ep_thin (d_f = 1e-4 m^2/s, ar = 0.16, against tools/ep_grid at
0.05 mm) on a cloud as a user gives it: geometry/box's uniform random fill with Shepard volumes,
which no relaxation has made regular. Such a cloud has close pairs, which make the explicit
diffusion limit tens of times smaller than the typical particle's, and lopsided neighbourhoods,
where no positive stencil exists among a particle's neighbours. Compared, each against its run
time: the scheme and operator before issue 23's part 4 (scheme split, widen 1), and after
(scheme auto, which takes imex there, and widened rows), with correction positive at 2 spacings
and entropic at 2.5; then the step of imex against its refinement, with either splitting; then
the finest run under a minute on three random clouds (seeds), with 3 spacings.
"""
import verify_ep_thin

# (correction, support in spacings, extra --set, label)
BEFORE = ("positive", 2, ["ep.scheme=split", "ep.widen=1"],
          "before: scheme split, widen 1, correction positive, support 2")
AFTER = [("positive", 2, [], "scheme auto (imex), widen 2, correction positive, support 2"),
         ("entropic", 2.5, [], "scheme auto (imex), widen 2, correction entropic, support 2.5")]


def run(R, h, correction, ratio, extra):
    r = verify_ep_thin.sph_run(R, h, "random", correction, ratio,
                               ["sph.volumes=shepard"] + list(extra))
    m = r["metrics"]
    r.update({"imex": int(m.get("ep.implicit_diffusion", 0)),
              "full": m.get("ep.dt_diffusion_full_limit", m.get("ep.dt_diffusion_limit")),
              "iterations": m.get("ep.implicit_iterations_mean"),
              "solve": m.get("ep.implicit_seconds", 0.0),
              "widened": m.get("ep.operator_widened_rows", 0)})
    return r


def study(R, build, threads, quick, table):
    ref = verify_ep_thin.grid_run(build, threads, R.scratch, 0.4e-3 if quick else 0.05e-3)
    r8, r9 = ref["p8"], ref["p9"]
    before_h = [0.5] if quick else [0.25, 0.15]
    after_h = {"positive": [0.5, 0.4] if quick else [0.25, 0.15, 0.125],
               "entropic": [0.5, 0.4] if quick else [0.25, 0.15, 0.125, 0.1]}
    before = [run(R, h, BEFORE[0], BEFORE[1], BEFORE[2]) for h in before_h]
    after = {c: [run(R, h, c, k, x) for h in after_h[c]] for c, k, x, _ in AFTER}
    h_step = 0.5 if quick else 0.15
    cfls = [0.5, 0.25] if quick else [1, 0.5, 0.25, 0.125, 0.0625]
    steps = [(cfl, run(R, h_step, "entropic", 2.5, ["ep.cfl=%g" % cfl])) for cfl in cfls]
    strang = [(cfl, run(R, h_step, "entropic", 2.5, ["ep.cfl=%g" % cfl, "ep.splitting=strang"]))
              for cfl in cfls[:-1]]
    # (spacing, support in spacings, splitting): each on the clouds of seeds 1 to 3
    h_seed = 0.5 if quick else 0.115
    seeded = [(h_seed, k, sp, [run(R, h_seed, "entropic", k,
                                   ["geometry.seed=%d" % seed, "ep.splitting=%s" % sp])
                               for seed in (1, 2, 3)])
              for k, sp in ((2.5, "lie"), (3, "lie"), (3, "strang"))]

    def err(v, ref_):
        return "%+.2f%%" % (100 * (v - ref_) / ref_)

    def row(label, r):
        return [label, "%g" % r["h"], r["particles"], "%.1f" % r["wall"], "%.2f" % r["setup"],
                "%.1f" % r["solve"], "%.3g" % (1e3 * r["dt"]), "%.3g" % (1e3 * r["full"]),
                "%.2f" % r["p8"], err(r["p8"], r8), "%.2f" % r["p9"], err(r["p9"], r9),
                r["not_activated"], "%d" % r["infeasible"], "%d" % r["widened"],
                "`%s`" % r["command"]]

    out = ["# EP on a uniform random cloud (issue 23, part 4)\n"]
    out.append("The thin-front slab above (d_f = %g m^2/s, ar = %g, the corner cube stimulated "
               "at 0.5/ms for 2 ms, until %g ms) on `geometry.fill=random` with "
               "`sph.volumes=shepard`: a cloud as a user gives it, that no relaxation has made "
               "regular. The reference is `tools/ep_grid` at %g mm (P8 - P1 %.3f ms, P9 - P1 "
               "%.3f ms): `%s`. The probes are read by MLS.\n"
               % (verify_ep_thin.D_F, verify_ep_thin.AR, 1e3 * verify_ep_thin.END,
                  1e3 * ref["dx"], r8, r9, ref["command"]))
    out.append("Columns: wall, the run's seconds on %d threads; setup, the operator's assembly "
               "(the widened rows included); solve, the implicit diffusion's BiCGSTAB; step, "
               "the step taken; explicit limit, the whole operator's forward-Euler limit "
               "(what `split` must stay below); rows widened, those given a positive stencil "
               "beyond their support (`ep.widen`); rows without one, those left first "
               "order.\n" % threads)
    rows = [row(BEFORE[3], r) for r in before]
    for c, k, x, label in AFTER:
        rows += [row(label, r) for r in after[c]]
    out.append(table(["scheme and operator", "spacing (mm)", "particles", "wall (s)",
                      "setup (s)", "solve (s)", "step (ms)", "explicit limit (ms)",
                      "P8 - P1 (ms)", "error", "P9 - P1 (ms)", "error", "not activated",
                      "rows without a positive stencil", "rows widened", "command"], rows))
    b = before[-1]
    same = [r for r in after["positive"] if r["h"] == b["h"]]
    ok = [r for r in after["entropic"]
          if abs(r["p8"] - r8) <= 0.03 * r8 and abs(r["p9"] - r9) <= 0.03 * r9]
    text = []
    if same:
        a = same[0]
        text.append("At %g mm the same operator runs in %.1f s with imex against %.1f s with "
                    "split (%.0f times faster; its step is %.0f times the explicit limit), and "
                    "the widened rows take its error from %s to %s (P8)."
                    % (b["h"], a["wall"], b["wall"], b["wall"] / a["wall"],
                       a["dt"] / a["full"], err(b["p8"], r8), err(a["p8"], r8)))
    if ok:
        text.append("Within 3%% of the reference: correction entropic at 2.5 spacings from "
                    "%g mm (%.1f s on %d threads)." % (ok[0]["h"], ok[0]["wall"], threads))
    else:
        text.append("No run of this table is within 3% of the reference.")
    out.append("\n" + " ".join(text) + "\n")
    out.append("## The step of imex\n")
    out.append("Correction entropic at 2.5 spacings and %g mm, the step at `ep.cfl` times the "
               "explicit rest's limit (0.5 the default; 1 the forward-Euler positivity bound of "
               "the rest). Against the finest step, and against the Richardson limit of the two "
               "finest (the scheme is first order in the step).\n" % h_step)
    f8, f9 = steps[-1][1]["p8"], steps[-1][1]["p9"]
    g8 = 2 * f8 - steps[-2][1]["p8"]
    g9 = 2 * f9 - steps[-2][1]["p9"]
    srows = []
    for cfl, r in steps:
        srows.append(["%g" % cfl, "%.3g" % (1e3 * r["dt"]), "%.1f" % r["wall"],
                      "%.2f" % r["iterations"], "%.3f" % r["p8"], err(r["p8"], f8),
                      err(r["p8"], g8), "%.3f" % r["p9"], err(r["p9"], f9), err(r["p9"], g9),
                      "`%s`" % r["command"]])
    out.append(table(["cfl", "step (ms)", "wall (s)", "BiCGSTAB iterations per step",
                      "P8 - P1 (ms)", "against the finest", "against the limit",
                      "P9 - P1 (ms)", "against the finest", "against the limit", "command"],
                     srows))
    d = steps[[c for c, _ in steps].index(0.5)][1] if 0.5 in cfls else steps[0][1]
    out.append("\nAt the default cfl 0.5 the step's error is %s (P8) and %s (P9) against the "
               "limit.\n" % (err(d["p8"], g8), err(d["p9"], g9)))
    out.append("With `ep.splitting=strang` (the reaction over half the step on each side of the "
               "diffusion), against the same limit (lie's):\n")
    trows = [["%g" % cfl, "%.3g" % (1e3 * r["dt"]), "%.1f" % r["wall"], "%.3f" % r["p8"],
              err(r["p8"], g8), "%.3f" % r["p9"], err(r["p9"], g9), "`%s`" % r["command"]]
             for cfl, r in strang]
    out.append(table(["cfl", "step (ms)", "wall (s)", "P8 - P1 (ms)", "against lie's limit",
                      "P9 - P1 (ms)", "against lie's limit", "command"], trows))
    out.append("\nStrang removes the splitting's first-order error, which slows the front, and "
               "keeps forward Euler's in the diffusion, which speeds it up: its error has the "
               "other sign, and is still first order.\n")
    out.append("## Three clouds\n")
    out.append("Correction entropic at %g mm, on the random clouds of seeds 1 to 3 "
               "(`geometry.seed`), at the default cfl 0.5: P8 - P1 and P9 - P1 against the "
               "reference, and the wall time on %d threads.\n" % (h_seed, threads))
    crows = []
    for h, k, sp, rs in seeded:
        crows.append(["%g" % k, sp] +
                     ["%s, %s" % (err(r["p8"], r8), err(r["p9"], r9)) for r in rs] +
                     ["%.1f" % max(r["wall"] for r in rs), "`%s`" % rs[-1]["command"]])
    out.append(table(["support (spacings)", "splitting", "seed 1: P8, P9", "seed 2", "seed 3",
                      "longest wall (s)", "command (seed 3)"], crows))
    good = [(k, sp, max(r["wall"] for r in rs)) for h, k, sp, rs in seeded
            if all(abs(r["p8"] - r8) <= 0.03 * r8 and abs(r["p9"] - r9) <= 0.03 * r9
                   for r in rs)]
    if good:
        out.append("\nWithin 3%% of the reference on all three clouds: %s.\n" % "; ".join(
            "%g spacings with %s, at most %.1f s" % g for g in good))
    else:
        out.append("\nNo setting here is within 3% of the reference on all three clouds.\n")
    return "\n".join(out) + "\n"
