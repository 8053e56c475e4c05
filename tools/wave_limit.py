#!/usr/bin/python3
"""Which particle limits a TL-SPH run's step, and at what strain: for each output step of
run.h5, the particle with the smallest `stable_step`, its reference position, J, the fibre and
sheet invariants I4f = f0.C f0, I4s = s0.C s0, I8 = f0.C s0 and C's extreme eigenvalues, with
the median particle's step beside it.

The run must write the fields stable_step and F, and for the invariants fibre and sheet:
  cardiosph run SCENE --set "output.fields=[X, F, fibre, sheet, stable_step]" --out OUT

usage: tools/wave_limit.py OUT_DIR [--every N]
Needs Debian's python3-numpy and python3-h5py.
"""
import argparse
import os
import sys

import h5py
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="the run's output folder (with run.h5)")
    ap.add_argument("--every", type=int, default=1, help="report every N-th output step")
    a = ap.parse_args()
    path = os.path.join(a.out, "run.h5")
    if not os.path.exists(path):
        sys.exit(f"wave_limit: {path}: no such file (run with --out {a.out})")
    with h5py.File(path, "r") as h:
        static = h["static"]
        X = static["X"][:] if "X" in static else None
        f0 = static["fibre"][:] if "fibre" in static else None
        s0 = static["sheet"][:] if "sheet" in static else None
        names = sorted(h["steps"].keys())
        if not names or "stable_step" not in h["steps"][names[0]] or "F" not in h["steps"][names[0]]:
            sys.exit(f"wave_limit: {path}: the run wrote no stable_step or F; add them to "
                     "output.fields")
        print("time (s)  particle  X (mm)                 step (us)  median (us)  J      "
              "I4f    I4s    I8      C min  C max")
        for name in names[::a.every]:
            g = h["steps"][name]
            dt = g["stable_step"][:]
            i = int(np.argmin(dt))
            F = g["F"][i].reshape(3, 3)
            C = F.T @ F
            ev = np.linalg.eigvalsh(C)
            inv = "  -      -      -     "
            if f0 is not None and s0 is not None:
                f, s = f0[i], s0[i]
                inv = f"{f @ C @ f:6.3f} {s @ C @ s:6.3f} {f @ C @ s:7.3f}"
            x = "" if X is None else "(" + ", ".join(f"{1e3 * c:6.1f}" for c in X[i]) + ")"
            print(f"{g.attrs.get('time', 0):8.3f}  {i:8d}  {x:22s} {1e6 * dt[i]:9.2f}  "
                  f"{1e6 * np.median(dt):11.2f}  {np.linalg.det(F):5.3f}  {inv} "
                  f"{ev[0]:6.3f} {ev[2]:6.3f}")


if __name__ == "__main__":
    main()
