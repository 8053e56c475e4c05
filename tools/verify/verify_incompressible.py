"""Land et al. 2015 problem 3 towards the incompressible limit, for verify.py: the scene at one
resolution with growing bulk modulus (equivalent Poisson ratios 0.49 to 0.4999), the apex
positions and J's range of each run, and the limit kappa -> infinity extrapolated from the two
stiffest runs (the penalty's error is first order in 1/kappa, i.e. in 1 - 2 nu).
"""

SCENE = "scenes/land_p3_contraction.yaml"
NUS = [0.49, 0.495, 0.499, 0.4999]


def study(R, resolution, quick, table):
    nus = NUS if not quick else NUS[:2]
    runs = []
    for nu in nus:
        s = R.run(SCENE, ["geometry.resolution=" + resolution, "mech.law.poisson_ratio=%g" % nu])
        runs.append((nu, s))
    # z(nu) = z_inf + C (1 - 2 nu): the limit through the two stiffest runs
    (n1, s1), (n2, s2) = runs[-2], runs[-1]
    limit = {}
    for probe in ("endo_apex", "epi_apex"):
        z1, z2 = [s["probes"][probe]["final"]["x"][2] * 1e3 for s in (s1, s2)]
        e1, e2 = 1 - 2 * n1, 1 - 2 * n2
        limit[probe] = z2 - (z1 - z2) * e2 / (e1 - e2)
    rows, within = [], []
    for nu, s in runs:
        m = s["metrics"]
        ze, zp = [s["probes"][p]["final"]["x"][2] * 1e3 for p in ("endo_apex", "epi_apex")]
        de = 100 * abs(ze - limit["endo_apex"]) / abs(limit["endo_apex"])
        dp = 100 * abs(zp - limit["epi_apex"]) / abs(limit["epi_apex"])
        within.append((nu, max(de, dp)))
        rows.append(["%g" % nu, m["mech.iterations_max"], "%.1f" % s["wall_seconds"],
                     "%.4f" % ze, "%.2f" % de, "%.4f" % zp, "%.2f" % dp,
                     "%.4f-%.4f" % (m["mech.j_min"], m["mech.j_max"]), "`%s`" % s["command"]])
    ok = [nu for nu, d in within if d < 0.5]
    L = ["## Problem 3 towards the incompressible limit", "",
         "`%s` at %s with growing bulk modulus, given as the equivalent Poisson ratio of the "
         "Guccione law's penalty (kappa = 2 mu0 (1 + nu) / (3 (1 - 2 nu))). The penalty's "
         "error is first order in 1 - 2 nu, so the limit is extrapolated linearly in 1 - 2 nu "
         "from the two stiffest runs: endocardial apex z = %.4f mm, epicardial %.4f mm. "
         "Iterations are the quasi-static relaxation's."
         % (SCENE, resolution, limit["endo_apex"], limit["epi_apex"]), ""]
    L.append(table(["poisson ratio", "iterations", "wall (s)", "endo apex z (mm)",
                    "to the limit (%)", "epi apex z (mm)", "to the limit (%)", "J range",
                    "command"], rows))
    L += ["", "Within 0.5%% of the limit at both apexes: %s." %
          (", ".join("nu = %g" % nu for nu in ok) if ok else "none of these runs"), ""]
    return "\n".join(L) + "\n", limit, within
