#!/usr/bin/python3
"""tools/wave_limit.py on a short run of the elastodynamics benchmark at 10 mm: each row's
particle is the one with the smallest stable_step, its step and J are that particle's, and the
invariants are those of its F and fibre frame; a run without the fields gets a clear error.

usage: test_wave_limit.py CARDIOSPH SOURCE_DIR WORK_DIR
"""
import os
import subprocess
import sys

import h5py
import numpy as np

cli, src, work = sys.argv[1:4]
os.makedirs(work, exist_ok=True)
tool = os.path.join(src, "tools", "wave_limit.py")
scene = os.path.join(src, "scenes", "elastodynamics_step1.yaml")
out = os.path.join(work, "with_fields")
subprocess.run([cli, "run", scene, "--set", "geometry.resolution=10mm", "--set", "time.end=0.3s",
                "--set", "output.every=0.1s", "--set",
                "output.fields=[X, F, fibre, sheet, stable_step]", "--out", out, "-q",
                "--threads", "2"], check=True)
rows = subprocess.run(["/usr/bin/python3", tool, out], check=True, capture_output=True,
                      text=True).stdout.splitlines()[1:]
with h5py.File(os.path.join(out, "run.h5"), "r") as h:
    names = sorted(h["steps"].keys())
    assert len(rows) == len(names), (rows, names)
    f0, s0 = h["static/fibre"][:], h["static/sheet"][:]
    for row, name in zip(rows, names):
        g = h["steps"][name]
        dt = g["stable_step"][:]
        i = int(np.argmin(dt))
        head, tail = row.split("(")[0].split(), row.split(")")[1].split()
        assert int(head[1]) == i, (row, i)
        step, median, J, I4f, I4s, I8 = (float(v) for v in tail[:6])
        F = g["F"][i].reshape(3, 3)
        C = F.T @ F
        assert abs(step - 1e6 * dt[i]) <= 0.01, (row, dt[i])
        assert abs(median - 1e6 * np.median(dt)) <= 0.01, row
        assert abs(J - np.linalg.det(F)) <= 1e-3, row
        for got, want in ((I4f, f0[i] @ C @ f0[i]), (I4s, s0[i] @ C @ s0[i]),
                          (I8, f0[i] @ C @ s0[i])):
            assert abs(got - want) <= 1e-3, (row, want)
    # the step shrinks as the apex stiffens under the load (0.3 s is past the turn)
    assert float(rows[-1].split(")")[1].split()[0]) < float(rows[0].split(")")[1].split()[0])

bare = os.path.join(work, "without_fields")
subprocess.run([cli, "run", scene, "--set", "geometry.resolution=10mm", "--set", "time.end=0.01s",
                "--out", bare, "-q", "--threads", "2"], check=True)
r = subprocess.run(["/usr/bin/python3", tool, bare], capture_output=True, text=True)
assert r.returncode != 0 and "no stable_step or F" in r.stderr, r.stderr
print("wave_limit: %d rows checked" % len(rows))
