#!/usr/bin/python3
"""`cardiosph fit`: recovering known passive parameters from synthetic tracks of
scenes/fit_passive.yaml (coarse: 3 mm), a fit killed and resumed that retraces the
uninterrupted one, and refused input.  Usage: test_fit.py CARDIOSPH SOURCE_DIR"""
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

CLI = sys.argv.pop(1) if len(sys.argv) > 1 else "build/bin/cardiosph"
SRC = sys.argv.pop(1) if len(sys.argv) > 1 else "."
SCENE = os.path.join(SRC, "scenes", "fit_passive.yaml")
COARSE = ["--set", "geometry.resolution=3mm", "--threads", "2"]
TRUTH = {"C": 800.0, "bf": 20.0}  # the start is the scene's: C = 1200 Pa, bf = 26.7


def record(d, noise="0 m"):
    """Synthetic tracks of 100 points at the known parameters."""
    path = os.path.join(d, "tracks.csv")
    p = subprocess.run([CLI, "run", SCENE, "--quiet", "--out", os.path.join(d, "truth"),
                        "--set", "mech.law.C=%g" % TRUTH["C"],
                        "--set", "mech.law.bf=%g" % TRUTH["bf"],
                        "--set", "synth.plugin=mech/point_tracks", "--set", "synth.record=" + path,
                        "--set", "synth.points=100", "--set", "synth.noise=" + noise] + COARSE,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return path


def fit(d, data, out, *args, wait=True):
    cmd = [CLI, "fit", SCENE, "--data", data, "--out", os.path.join(d, out)] + COARSE + list(args)
    if not wait:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return subprocess.run(cmd, capture_output=True, text=True)


def result(d, out):
    res = {}
    with open(os.path.join(d, out, "result.txt")) as f:
        for line in f:
            w = line.split()
            if w[0] == "param":
                res[w[1]] = float(w[5])
            elif w[0] in ("rmsd_start", "rmsd_best"):
                res[w[0]] = float(w[1])
    return res


def evals(d, out):
    with open(os.path.join(d, out, "evals.csv")) as f:
        return [line.split(",")[:5] for line in f.read().splitlines()[1:]]


class Fit(unittest.TestCase):
    def test_recovery(self):
        with tempfile.TemporaryDirectory() as d:
            data = record(d)
            p = fit(d, data, "bobyqa", "--params", "C,bf", "--method", "bobyqa")
            self.assertEqual(p.returncode, 0, p.stderr)
            r = result(d, "bobyqa")
            print("bobyqa: C %.6g Pa, bf %.6g; rmsd %.3g -> %.3g m" %
                  (r["C"], r["bf"], r["rmsd_start"], r["rmsd_best"]), file=sys.stderr)
            self.assertLess(abs(r["C"] / TRUTH["C"] - 1), 0.01)
            self.assertLess(abs(r["bf"] / TRUTH["bf"] - 1), 0.01)
            self.assertGreater(r["rmsd_start"], 1e-5)  # the start is visibly off
            self.assertLess(r["rmsd_best"], 1e-2 * r["rmsd_start"])  # --ftol stops it
            self.assertTrue(os.path.exists(os.path.join(d, "bobyqa", "best", "run.h5")))

    def test_killed_fit_resumes_on_the_same_path(self):
        with tempfile.TemporaryDirectory() as d:
            data = record(d, "0.02 mm")
            args = ["--params", "C,bf", "--max-evals", "10", "--quiet"]
            p = fit(d, data, "whole", *args)
            self.assertEqual(p.returncode, 0, p.stderr)
            whole = evals(d, "whole")
            self.assertEqual(len(whole), 10)
            # the same fit, killed after its fourth evaluation, then a cut line appended
            q = fit(d, data, "cut", *args, wait=False)
            log = os.path.join(d, "cut", "evals.csv")
            t0 = time.time()
            while time.time() - t0 < 60:
                if os.path.exists(log) and len(open(log).read().splitlines()) >= 5:
                    break
                time.sleep(0.05)
            q.send_signal(signal.SIGKILL)
            q.communicate()
            done = len(evals(d, "cut"))
            self.assertLess(done, 10)
            with open(log, "a") as f:
                f.write("%d,ok,0.00012" % (done + 1))
            p = fit(d, data, "cut", "--params", "C,bf", "--max-evals", "10")
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIn("replaying %d logged evaluations" % done, p.stderr)
            self.assertEqual(evals(d, "cut"), whole)
            # a larger budget goes on from there
            p = fit(d, data, "cut", "--params", "C,bf", "--max-evals", "12", "--quiet")
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertEqual(evals(d, "cut")[:10], whole)
            self.assertEqual(len(evals(d, "cut")), 12)
            # another fit in the same folder is refused
            p = fit(d, data, "cut", "--params", "C,bt")
            self.assertEqual(p.returncode, 1)
            self.assertIn("holds another fit", p.stderr)

    def test_refused(self):
        with tempfile.TemporaryDirectory() as d:
            data = record(d)
            cases = [
                (["--params", "C,nope"], "has no real parameter 'nope'"),
                (["--params", "C", "--bounds", "C=2kPa:3kPa"], "must hold its start"),
                (["--params", "C", "--bounds", "C=1:2:3"], "--bounds C=1:2:3: "),
                (["--params", "C", "--bounds", "bf=1:30"], "not NAME=LOW:HIGH"),
                (["--params", "C", "--method", "simplex"], "nelder-mead or bobyqa"),
                (["--params", "C", "--log", "bf"], "not one of --params"),
                (["--params", "C", "--ftol", "1 kPa"], "--ftol"),
                (["--params", "C,C"], "names C twice"),
                (["--params", "ep.d_f"], "no instance 'ep'"),
            ]
            for args, needle in cases:
                p = fit(d, data, "bad", *args)
                self.assertEqual(p.returncode, 1, (args, p.stderr))
                self.assertIn(needle, p.stderr, args)
            p = subprocess.run([CLI, "fit", SCENE, "--data", os.path.join(d, "none.csv"),
                                "--params", "C"], capture_output=True, text=True)
            self.assertEqual(p.returncode, 1)
            self.assertIn("none.csv", p.stderr)


if __name__ == "__main__":
    unittest.main()
