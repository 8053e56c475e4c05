"""The independent finite-element references of tools/fem for verify.py (part `fem`).

They take hours, so their results are kept in docs/verification/fem_reference.json (each
run's command, its summary and, for the elastodynamics, its time series) and the other
parts read them from there; `make verify` does not rerun them. `verify.py --only fem --docs
docs` runs the planned runs that the file does not hold yet, in the order of PLAN, and adds
each to the file as it finishes, so a study that is stopped keeps what it ran and the next
one goes on from there (--fem-jobs runs several at once; --fem-budget starts no run after
that many minutes).

  * The thin-front LV (tools/fem/ep_lv.py): P1 elements with a lumped and with a consistent
    mass matrix, refined, for the scene's apical stimulus and a weaker one (a smaller
    radius). The two masses converge from opposite sides (the lumped one's fronts are too
    slow, the consistent one's too fast), so their finest runs bracket the continuum value.
  * The cardiac elastodynamics benchmark, step 0B (tools/fem/elastodynamics.py): P2 elements
    on a 5 mm mesh (two elements, five nodes, across the wall) with the benchmark's
    conditions, to 0.3 s, with the epicardial springs along the flat facets' normals (as a
    finite-element code has them) and along the exact ellipsoid's (as the particles have
    them): the turn, the slide and the volume that the particle runs are held against.
"""
import concurrent.futures
import json
import os
import shlex
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
JSON = "fem_reference.json"
EP_LV = "tools/fem/ep_lv.py"
ELASTO = "tools/fem/elastodynamics.py"
# The stimuli: the scene's (radius 5 mm, 5/ms for 2 ms at the apex) and a weaker one, whose
# smaller region gives a less favourable source-sink balance.
STIMULI = [("scene", "the scene's: radius 5 mm, 5/ms for 2 ms", []),
           ("weak", "weaker: radius 2.5 mm, 5/ms for 2 ms", ["--radius", "2.5mm"])]
MASSES = ("lumped", "consistent")


def ep_run(stimulus, mass, h_mm, quick=False):
    extra = dict((n, e) for n, _, e in STIMULI)[stimulus]
    args = ["--h", "%gmm" % h_mm, "--mass", mass] + extra + (["--end", "30ms"] if quick else [])
    return ("ep_lv", dict(stimulus=stimulus, mass=mass), EP_LV, args)


def elasto_run(case, h, degree, dt, end, form, normal):
    args = ["--case", case, "--h", h, "--degree", str(degree), "--dt", dt, "--end", end,
            "--formulation", form, "--epi-normal", normal]
    return ("elastodynamics", {}, ELASTO, args)


def torsion_run(h):
    return ("torsion", {}, ELASTO, ["--case", "step0b", "--h", h, "--degree", "1",
                                    "--torsion-only"])


TORSION_MESHES = ["10mm", "7mm", "5mm", "3.5mm", "2.5mm"]

# Every planned run, the most telling first: what a stopped study leaves out is the finest
# and the dearest. Wall times on 2 cores (one run per core): the LV lumped 1 to 0.35 mm in
# 0.5 to 6 minutes, 0.25 mm 23 minutes; consistent 4, 5, 15 and 42 minutes; each 10 mm
# elastodynamics run a few minutes, each 5 mm one 80 to 110.
PLAN = ([torsion_run(h) for h in TORSION_MESHES] +
        [elasto_run("step0b", "5mm", 2, "1ms", "0.3s", "displacement", "exact")] +
        [ep_run(st, "lumped", h) for st in ("weak", "scene") for h in (1.0, 0.7, 0.5, 0.35)] +
        [ep_run(st, "consistent", h) for st in ("weak", "scene") for h in (1.0, 0.7, 0.5)] +
        [elasto_run("step0b", "10mm", 2, "1ms", "0.3s", "displacement", n)
         for n in ("facet", "exact")] +
        [elasto_run("step0b", "5mm", 2, "1ms", "0.3s", "displacement", "facet")] +
        [ep_run(st, "lumped", 0.25) for st in ("weak", "scene")] +
        [ep_run(st, "consistent", 0.35) for st in ("weak", "scene")] +
        [elasto_run("step0b", "5mm", 2, "1ms", "0.3s", "mixed", n) for n in ("exact", "facet")])
PLAN_QUICK = ([ep_run(st, m, h, quick=True) for st, _, _ in STIMULI
               for m, hs in (("lumped", (3.0, 2.5)), ("consistent", (3.0,))) for h in hs] +
              [elasto_run("step0b", "15mm", 1, "2ms", "10ms", "mixed", "facet"),
               torsion_run("15mm")])


def python_command(script, args):
    return " ".join(["/usr/bin/python3", script] + [shlex.quote(a) for a in args])


def run(script, args, out):
    """Runs a tools/fem script into out; returns its summary with the command (without
    --out), or exits the study with the script's error."""
    shown = python_command(script, args)
    print("  " + shown, flush=True)
    t0 = time.time()
    proc = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, script)] + args +
                          ["--out", out], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit("verify: this run failed:\n  %s\n%s" % (shown, proc.stderr.strip()[-2000:]))
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    summary["command"] = shown
    summary["elapsed"] = time.time() - t0
    return summary


def read_csv(path):
    """A CSV file of numbers with a header line, as {column: [values]}."""
    with open(path) as f:
        lines = f.read().split("\n")
    head = lines[0].split(",")
    cols = {h: [] for h in head}
    for line in lines[1:]:
        if line:
            for h, v in zip(head, line.split(",")):
                cols[h].append(float(v))
    return cols


def save(path, runs):
    """Writes the stored runs at once, with any that another study has added to the file
    meanwhile (through a temporary file: a study stopped while writing keeps the previous
    file)."""
    mine = {r["command"] for r in runs}
    merged = list(runs) + [r for r in stored(path) if r["command"] not in mine]
    with open(path + ".tmp", "w") as f:  # one run per line: a diff shows which runs changed
        f.write('{"runs": [\n' + ",\n".join(json.dumps(r) for r in merged) + "\n]}\n")
    os.replace(path + ".tmp", path)


def stored(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return json.load(f).get("runs", [])


def study(quick, scratch, figdir, table, jobs=1, budget_minutes=None):
    """Runs what the plan holds and the stored file does not (everything with quick, into
    figdir), adding each run to the file as it finishes; returns the part's text."""
    plan = PLAN_QUICK if quick else PLAN
    path = os.path.join(figdir, JSON)
    runs = [] if quick else stored(path)
    have = {r["command"] for r in runs}
    todo = [p for p in plan if python_command(p[2], p[3]) not in have]
    t0 = time.time()

    def one(k, entry):
        kind, tags, script, args = entry
        s = run(script, args, os.path.join(scratch, "fem%03d" % k))
        s.pop("settings", None)
        s.update(kind=kind, **tags)
        if kind == "elastodynamics":
            s["series"] = read_csv(os.path.join(scratch, "fem%03d" % k, "series.csv"))
        return s

    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        pending = set()
        queue = list(enumerate(todo))
        while queue or pending:
            while queue and len(pending) < max(1, jobs):
                if budget_minutes is not None and time.time() - t0 > 60 * budget_minutes:
                    print("  fem: the budget of %g minutes is spent; %d planned runs left "
                          "for a later study" % (budget_minutes, len(queue)), flush=True)
                    queue = []
                    break
                pending.add(pool.submit(one, *queue.pop(0)))
            if not pending:
                break
            done, pending = concurrent.futures.wait(
                pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for d in done:
                runs.append(d.result())
                save(path, runs)
    # the file, with what concurrent studies added to it
    return render(views(stored(path) or runs, plan), len(plan), table)


def views(runs, plan):
    """The stored runs that the plan names, by problem: ep_lv[stimulus][mass] from coarse to
    fine, the elastodynamics and the torsion runs in the plan's order."""
    by = {r["command"]: r for r in runs}
    ref = {"ep_lv": {n: {m: [] for m in MASSES} for n, _, _ in STIMULI}, "elastodynamics": [],
           "torsion": []}
    for kind, tags, script, args in plan:
        r = by.get(python_command(script, args))
        if r is None:
            continue
        if kind == "ep_lv":
            ref["ep_lv"][tags["stimulus"]][tags["mass"]].append(r)
        else:
            ref[kind].append(r)
    for n in ref["ep_lv"]:
        for m in MASSES:
            ref["ep_lv"][n][m].sort(key=lambda r: -r["h"])
    return ref


def render(ref, planned, table):
    rows = []
    count = 0
    for name, label, _ in STIMULI:
        for mass in MASSES:
            for s in ref["ep_lv"][name][mass]:
                count += 1
                rows.append([label, mass, "%g" % (s["h"] * 1e3), s["vertices"],
                             "%g" % (s["dt"] * 1e3), "%.1f" % s["wall_seconds"],
                             "%.2f" % (1e3 * s["latest"]), "%.2f" % (1e3 * s["mean"]),
                             s["not_activated"], "`%s`" % s["command"]])
    ed_rows = []
    for s in ref["elastodynamics"]:
        count += 1
        ed_rows.append([s["case"], "%g" % (s["h"] * 1e3),
                        "P%d, %s" % (s["degree"], s["formulation"]), s["epi_normal"], s["dofs"],
                        "%g" % (s["dt"] * 1e3), "%g" % s["end"], s["newton_iterations"],
                        "%.0f" % s["wall_seconds"], s["status"], "`%s`" % s["command"]])
    tor_rows = []
    for s in ref["torsion"]:
        count += 1
        t = s["torsion"]
        tor_rows.append(["%g" % (s["h"] * 1e3), s["vertices"], "%.3g" % t["epi_facet"],
                         "%.1e" % t["epi_exact"], "%.3f" % t["base"], "`%s`" % s["command"]])
    L = ["# The independent finite-element references (tools/fem)\n",
         "Legacy FEniCS (Debian's python3-dolfin) on gmsh meshes; they share no code with the "
         "plug-ins. Their results are kept in `docs/verification/%s`, which the parts above "
         "read; this part adds the planned runs it does not hold yet (%d of %d are held; "
         "`tools/verify/verify_fem.py` lists the plan). Wall times: one process each, two at "
         "a time on the machine below.\n" % (JSON, count, planned),
         "The thin-front LV (`%s`): P1 elements, forward Euler at the step shown (at most "
         "half the stability limit of the explicit diffusion), nodal ionic currents, the "
         "stimulus on the nodes within its radius of the epicardial apex:\n" % EP_LV,
         table(["stimulus", "mass", "h (mm)", "vertices", "dt (ms)", "wall (s)",
                "latest (ms)", "mean (ms)", "not activated", "command"], rows), "",
         "The cardiac elastodynamics benchmark (`%s`): Lagrange elements, the "
         "generalized-alpha method (spectral radius 0.5), Newton with the exact Jacobian; "
         "epicardial normal: the springs' N, the flat facets' or the exact ellipsoid's:\n" %
         ELASTO,
         table(["case", "h (mm)", "elements", "epicardial normal", "dofs", "dt (ms)",
                "end (s)", "Newton iterations", "wall (s)", "status", "command"], ed_rows), "",
         step0b(ref["elastodynamics"], table),
         "The supports' stiffness against a small rigid turn about the long axis in the "
         "reference state (`--torsion-only`, N m/rad): the epicardial springs along N give "
         "alpha_epi int ((e_x x X).N)^2 dA, which vanishes for the exact ellipsoid's normal "
         "(the turn is tangent to it: the particles' case) but not for the flat facets' of a "
         "finite-element mesh, where it falls as h^2; the base's springs give alpha_base int "
         "|e_x x X|^2 dA, the benchmark's only physical resistance to the turn. Under the "
         "pressure the springs' pre-tension lowers every row alike, by a term of the order "
         "of 2 p V_epi (about 11 N m/rad at the peak 16 kPa, with V_epi = 340 mL inside "
         "the epicardium): the turn shortens each spring by r N_r (1 - cos theta).\n",
         table(["h (mm)", "vertices", "epicardium, facet normals", "epicardium, exact normals",
                "base", "command"], tor_rows), ""]
    return "\n".join(L) + "\n"


def step0b(runs, table):
    """Step 0B's turn, slide and volume in the finite-element runs (the elastodynamics part
    sets the particles' beside them)."""
    import verify_elastodynamics as ve  # it imports this module: here, not at the top
    entries = [("P%d %s, %s normals, %g mm" % (s["degree"], s["formulation"], s["epi_normal"],
                                               s["h"] * 1e3), s["dofs"], s["wall_seconds"]) +
               tuple(ve.curves(s["series"], fem=True)) + ("",)
               for s in runs if s["case"] == "step0b"]
    if not entries:
        return ""
    return ("Step 0B: p1's turn about the long axis (degrees) / p0's axial displacement (mm) / "
            "the cavity volume (mL):\n\n" + ve.step0b_table(entries, table) + "\n")


def load(figdir):
    """The stored references (views()) from the folder being written, else the
    repository's; None where neither holds any."""
    for folder in (figdir, os.path.join(ROOT, "docs", "verification")):
        runs = stored(os.path.join(folder, JSON))
        if runs:
            return views(runs, PLAN + PLAN_QUICK)
    return None
