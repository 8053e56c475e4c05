#!/usr/bin/python3
"""`cardiosph sweep`: the table of a full design with failing runs, resuming, a refused plan,
a bad key caught before any run, and a sweep killed in the middle, which leaves whole rows and
resumes.  Usage: test_sweep.py CARDIOSPH"""
import csv
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

CLI = sys.argv.pop(1) if len(sys.argv) > 1 else "build/bin/cardiosph"

SCENE = """geometry: {plugin: geometry/box, size: [2 mm, 2 mm, 2 mm], spacing: 1 mm}
fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}
lv: {plugin: mech/sphere0d, law: {plugin: guccione, C: 1 kPa}, radius: 30 mm,
     thickness: 10 mm, tissue_viscosity: 50 Pa*s}
pv: {plugin: circulation/prescribed, cavity: lv, pressure: 1 kPa, ramp: 0.2 s}
time: {end: %s, dt: 1 ms}
output: {every: 1 s}
"""
DESIGN = """design: full
factors:
  - {key: lv.radius, levels: [20 mm, 30 mm]}
  - {key: pv.pressure, levels: [500 Pa, 1 kPa, 2 kPa]}
  - {key: lv.thickness, levels: [10 mm, 0 mm]}
metrics: [lv.volume, lv.stretch_max]
"""


def sweep(d, *args):
    return subprocess.run([CLI, "sweep", os.path.join(d, "scene.yaml"), "--design",
                           os.path.join(d, "design.yaml"), "--out", os.path.join(d, "out")]
                          + list(args), capture_output=True, text=True)


def table(d):
    with open(os.path.join(d, "out", "table.csv"), newline="") as f:
        return list(csv.DictReader(f))


def setup(d, end="1 s", design=DESIGN):
    with open(os.path.join(d, "scene.yaml"), "w") as f:
        f.write(SCENE % end)
    with open(os.path.join(d, "design.yaml"), "w") as f:
        f.write(design)


class Sweep(unittest.TestCase):
    def test_table_failures_resume(self):
        with tempfile.TemporaryDirectory() as d:
            setup(d)
            p = sweep(d, "--jobs", "2")
            self.assertEqual(p.returncode, 0, p.stderr)
            rows = table(d)
            self.assertEqual(len(rows), 12)
            ok = [r for r in rows if r["status"] == "ok"]
            bad = [r for r in rows if r["status"] == "failed"]
            self.assertEqual(len(ok), 6)
            self.assertEqual(len(bad), 6)
            for r in bad:  # recorded with the exit code of `cardiosph run` and its message
                self.assertEqual(r["exit_code"], "1")
                self.assertIn("lv.thickness", r["message"])
                self.assertEqual(r["lv.volume"], "")
            for r in ok:  # the sphere's volume grows with the pressure at each radius
                self.assertGreater(float(r["lv.volume"]), 0)
            v = {(r["lv.radius"], r["pv.pressure"]): float(r["lv.volume"]) for r in ok}
            self.assertLess(v[("30 mm", "500 Pa")], v[("30 mm", "2 kPa")])
            self.assertEqual(sorted(set(r["coded:lv.radius"] for r in rows)), ["-1", "1"])
            self.assertEqual(sorted(set(r["coded:pv.pressure"] for r in rows)), ["0", "1", "2"])
            # resuming redoes only the run whose result is gone
            os.remove(os.path.join(d, "out", "runs", "0003.result"))
            stamp = os.path.getmtime(os.path.join(d, "out", "runs", "0001.result"))
            p = sweep(d)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIn("11 of 12 runs already done", p.stderr)
            self.assertEqual(os.path.getmtime(os.path.join(d, "out", "runs", "0001.result")), stamp)
            self.assertEqual(len(table(d)), 12)
            # other overrides for the same plan are refused
            p = sweep(d, "--set", "time.end=2s")
            self.assertEqual(p.returncode, 1)
            self.assertIn("other overrides", p.stderr)
            # another plan in the same folder is refused
            setup(d, design=DESIGN.replace("2 kPa", "3 kPa"))
            p = sweep(d)
            self.assertEqual(p.returncode, 1)
            self.assertIn("holds another sweep", p.stderr)

    def test_check_loads_every_run(self):
        with tempfile.TemporaryDirectory() as d:
            good = DESIGN.replace("[10 mm, 0 mm]", "[10 mm, 5 mm]")
            setup(d, design=good)
            p = sweep(d, "--check")
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIn("the 12 runs of this design load", p.stdout)
            self.assertFalse(os.path.exists(os.path.join(d, "out")))  # nothing written
            # DESIGN's zero thickness is out of its parameter's range: its first such run
            setup(d)
            p = sweep(d, "--check")
            self.assertEqual(p.returncode, 1)
            self.assertIn("run 6 (lv.radius=20 mm, pv.pressure=500 Pa, lv.thickness=0 mm) "
                          "does not load", p.stderr)
            self.assertIn("out of range", p.stderr)
            # the design's own scene, when no SCENE is given
            setup(d, design="scene: scene.yaml\n" + good)
            p = subprocess.run([CLI, "sweep", "--design", os.path.join(d, "design.yaml"),
                                "--check"], capture_output=True, text=True)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIn(os.path.join(d, "scene.yaml"), p.stdout)

    def test_bad_key_before_any_run(self):
        with tempfile.TemporaryDirectory() as d:
            setup(d, design=DESIGN.replace("lv.radius", "lv.radiu"))
            p = sweep(d)
            self.assertEqual(p.returncode, 1)
            self.assertIn("did you mean 'radius'", p.stderr)
            self.assertFalse(os.path.exists(os.path.join(d, "out", "table.csv")))
            setup(d, design="design: full\nfactors: [{key: lv.radius, levels: [1]}]\n")
            p = sweep(d)
            self.assertEqual(p.returncode, 1)
            self.assertIn("design.yaml:2:", p.stderr)

    def test_killed_sweep_leaves_whole_rows(self):
        with tempfile.TemporaryDirectory() as d:
            setup(d, end="20 s")  # about 1 s a run
            p = subprocess.Popen([CLI, "sweep", os.path.join(d, "scene.yaml"), "--design",
                                  os.path.join(d, "design.yaml"), "--out",
                                  os.path.join(d, "out"), "--jobs", "2", "--quiet"],
                                 start_new_session=True)
            deadline = time.time() + 60
            while time.time() < deadline and not os.path.exists(os.path.join(d, "out",
                                                                             "table.csv")):
                time.sleep(0.05)
            time.sleep(0.3)
            os.killpg(p.pid, signal.SIGKILL)  # the sweep and its workers, mid-run
            p.wait()
            rows = table(d)
            self.assertGreater(len(rows), 0)
            self.assertLess(len(rows), 12)
            with open(os.path.join(d, "out", "table.csv")) as f:
                widths = set(len(r) for r in csv.reader(f))
            self.assertEqual(len(widths), 1)  # every row whole
            q = sweep(d, "--jobs", "2")
            self.assertEqual(q.returncode, 0, q.stderr)
            self.assertIn("resuming", q.stderr)
            self.assertEqual(len(table(d)), 12)


if __name__ == "__main__":
    unittest.main()
