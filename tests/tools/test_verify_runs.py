#!/usr/bin/python3
"""The verification study's memory of its runs, with a stand-in for the cardiosph command
that counts its calls: verify.py --runs keeps each output folder and reuses a finished run of
the same command and solver sources; the elastodynamics part's store (verify_elastodynamics
case_run) keeps each run's record in a file that a later study reads instead of running."""
import json
import os
import shutil
import stat
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "tools", "verify"))
import verify  # noqa: E402
import verify_elastodynamics  # noqa: E402

# Writes a summary and a series into --out, and one line per call into CALLS; a scene whose
# name holds "broken" stops as a numerical failure does (exit 2, status "failed").
FAKE = """#!/bin/sh
out=""
while [ $# -gt 0 ]; do
  if [ "$1" = "--out" ]; then out="$2"; shift; fi
  shift
done
mkdir -p "$out"
echo call >> "%(calls)s"
printf 'time,p0.x.x,p0.x.y,p0.x.z,p1.x.x,p1.x.y,p1.x.z,lv.volume,extra\\n' > "$out/series.csv"
printf '0,0.025,0.03,0,0,0.03,0,0.000168123456789,1\\n' >> "$out/series.csv"
printf '0.01,0.0251234567891,0.03,0,0,0.03,0.0001,0.000169,2\\n' >> "$out/series.csv"
if [ -e "%(broken)s" ]; then
  echo '{"status": "failed", "error": "numerical failure", "particles": 7, "wall_seconds": 1.5, "simulated_time": 0.01}' > "$out/summary.json"
  exit 2
fi
echo '{"status": "ok", "particles": 7, "wall_seconds": 1.5, "simulated_time": 0.01}' > "$out/summary.json"
"""


class Memory(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="cardiosph-test-verify-")
        self.calls = os.path.join(self.tmp, "calls")
        self.broken = os.path.join(self.tmp, "broken")
        os.makedirs(os.path.join(self.tmp, "build", "bin"))
        cli = os.path.join(self.tmp, "build", "bin", "cardiosph")
        with open(cli, "w") as f:
            f.write(FAKE % {"calls": self.calls, "broken": self.broken})
        os.chmod(cli, os.stat(cli).st_mode | stat.S_IEXEC)

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def runner(self, runs=None):
        scratch = tempfile.mkdtemp(dir=self.tmp)
        return verify.Runner(os.path.join(self.tmp, "build"), 2, scratch, runs)

    def count(self):
        if not os.path.exists(self.calls):
            return 0
        with open(self.calls) as f:
            return len(f.read().split())

    def test_runs_folder_reuses_the_same_command_and_solver(self):
        runs = os.path.join(self.tmp, "runs")
        os.makedirs(runs)
        a = self.runner(runs).run("scenes/x.yaml", ["time.end=1s"], keep=True)
        self.assertEqual(self.count(), 1)
        self.assertTrue(os.path.exists(os.path.join(a["out"], "series.csv")))
        R = self.runner(runs)
        b = R.run("scenes/x.yaml", ["time.end=1s"])
        self.assertEqual(self.count(), 1)  # reused, not run
        self.assertEqual(b["command"], a["command"])
        self.assertEqual(b["particles"], 7)
        R.run("scenes/x.yaml", ["time.end=2s"])  # another command runs
        self.assertEqual(self.count(), 2)
        R.version += "+other"  # other solver sources: run again
        R.run("scenes/x.yaml", ["time.end=1s"])
        self.assertEqual(self.count(), 3)

    def test_without_runs_folder_nothing_is_kept(self):
        R = self.runner()
        R.run("scenes/x.yaml", [])
        R.run("scenes/x.yaml", [])
        self.assertEqual(self.count(), 2)
        self.assertEqual(os.listdir(R.scratch), [])

    def test_store_keeps_records_and_failed_runs(self):
        path = os.path.join(self.tmp, verify_elastodynamics.STORE)
        records = []
        s = verify_elastodynamics.case_run(self.runner(), records, path, "step1",
                                           ["geometry.resolution=5mm"])
        self.assertEqual(self.count(), 1)
        with open(path) as f:
            kept = json.load(f)["runs"]
        self.assertEqual(len(kept), 1)
        self.assertEqual(sorted(kept[0]["series"]), sorted(verify_elastodynamics.SERIES))
        self.assertEqual(kept[0]["series"]["p0.x.x"][1], 0.02512346)  # seven digits
        self.assertEqual(s["solver"], verify.solver_version())
        # a later study, from the file alone
        again = verify_elastodynamics.case_run(self.runner(), verify_elastodynamics.verify_fem
                                               .stored(path), path, "step1",
                                               ["geometry.resolution=5mm"])
        self.assertEqual(self.count(), 1)
        self.assertEqual(again["series"], s["series"])
        # a numerical failure is a record too (its curves end where it stopped)
        open(self.broken, "w").close()
        f = verify_elastodynamics.case_run(self.runner(), records, path, "step0b",
                                           ["geometry.resolution=5mm"])
        self.assertEqual(f["status"], "failed")
        self.assertEqual(self.count(), 2)
        with open(path) as fh:
            self.assertEqual(len(json.load(fh)["runs"]), 2)


if __name__ == "__main__":
    unittest.main()
