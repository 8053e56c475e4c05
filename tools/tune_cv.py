#!/usr/bin/python3
"""Calibrate the EP's diffusivities to a cloud's spacing, so that its conduction velocities are
the converged ones.

On a coarse cloud the Mitchell-Schaeffer front (about 0.3 mm wide at the default d_f) is far
thinner than the spacing: the wave jumps from particle to particle, slower than the continuum
wave, and below a coupling strength it stops. The usual remedy in cardiac modelling is to tune
the conductivities to the mesh (Costa et al. 2013, "An automatic parameterization strategy for
cardiac electrophysiology simulations", Computing in Cardiology 40: 373-376): choose d_f and ar
such that a planar wave on a slab with the same spacing, kernel and neighbour count travels at
the velocities the converged model has along and across the fibres.

This tool does that with the plug-in itself: it writes a slab scene (30 x 6 x 4 spacings, a
lattice like geometry/land_ellipsoid's, the face x = 0 stimulated), runs `cardiosph run` on it
with the fibres along x (the velocity along them) and along y (across), fits the activation
time against x over the slab's middle half, and corrects d_f, then ar, by a secant step in
log-log until both velocities are within --tol of their targets.

The default targets are the converged velocities of the default parameters: the independent
finite-difference solver (tools/ep_grid) gives 0.5698, 0.5861, 0.5904 m/s along and 0.2184,
0.2315, 0.2354 m/s across at 0.4, 0.2, 0.1 mm (docs/VERIFICATION.md, "Conduction velocities");
its differences fall by 3.8 and 3.4 per halving, second order, so the Richardson limits are
0.5904 + 0.0043/3 = 0.592 m/s and 0.2354 + 0.0039/3 = 0.237 m/s.

Usage: tools/tune_cv.py --spacing 5mm --neighbours 30 [--angles] [--build build] [--threads 2]
The last two lines printed are the scene settings (ep.d_f, ep.ar), as found and rounded to
three digits, each with the velocities it gives: the wave's velocity jumps with the
parameters on a coarse cloud, so the rounded values may give a slightly different one.
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "verify"))
from verify_ep import read_map  # noqa: E402  (X and activation_time of a run folder)

SCENE = """\
# written by tools/tune_cv.py: a planar wave on a lattice slab
scene: tune_cv
time: {{end: {end} s}}
output: {{every: {end} s, fields: [X, activation_time]}}
geometry: {{plugin: geometry/box, size: [{lx} m, {ly} m, {lz} m], spacing: {h} m}}
fibres: {{plugin: geometry/fibres_constant, direction: [{fx:.17g}, {fy:.17g}, 0], sheet: [0, 0, 1]}}
sph: {{kernel: {kernel}, {support}}}
ep:
  plugin: ep/mitchell_schaeffer
  d_f: {d_f} m^2/s
  ar: {ar}
{extra}  stimuli:
    - {{shape: set, set: x0, amplitude: 5 1/ms, duration: 2 ms}}
"""


def length(text):
    """'5mm', '5 mm', '0.005' -> metres."""
    text = text.replace(" ", "")
    for unit, f in (("mm", 1e-3), ("cm", 1e-2), ("um", 1e-6), ("m", 1.0)):
        if text.endswith(unit):
            return float(text[: -len(unit)]) * f
    return float(text)


class Slab:
    def __init__(self, args, scratch):
        self.args = args
        self.scratch = scratch
        self.runs = 0
        h = args.spacing
        self.lx, self.ly, self.lz = 30 * h, 6 * h, 4 * h
        if args.support_radius > 0:
            self.support = "support_radius: %g m" % args.support_radius
        else:
            self.support = "neighbours: %d" % args.neighbours

    def velocity(self, direction, d_f, ar, target):
        """The planar wave's velocity (m/s) along x, with the fibres along x ("along"), y
        ("across") or at an angle in degrees from x in the xy plane (a number)."""
        a = self.args
        self.runs += 1
        if direction == "along":
            fx, fy = 1, 0
        elif direction == "across":
            fx, fy = 0, 1
        else:
            fx, fy = math.cos(math.radians(direction)), math.sin(math.radians(direction))
        end = 1.5 * self.lx / target + 0.02
        extra = "".join("  %s: %s\n" % tuple(kv.split("=", 1)) for kv in a.ep)
        scene = os.path.join(self.scratch, "slab%03d.yaml" % self.runs)
        with open(scene, "w") as f:
            f.write(SCENE.format(end=end, lx=self.lx, ly=self.ly, lz=self.lz, h=a.spacing,
                                 fx=fx, fy=fy, kernel=a.kernel, support=self.support,
                                 d_f=d_f, ar=ar, extra=extra))
        out = os.path.join(self.scratch, "out%03d" % self.runs)
        exe = os.path.join(a.build, "bin", "cardiosph")
        proc = subprocess.run([exe, "run", scene, "--out", out, "--threads", str(a.threads)],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            sys.exit("tune_cv: the slab run failed (d_f %g, ar %g):\n%s"
                     % (d_f, ar, proc.stderr.strip()))
        X, t = read_map(out)
        mid = (X[:, 0] >= 0.25 * self.lx - 1e-9) & (X[:, 0] <= 0.75 * self.lx + 1e-9)
        if np.any(t[mid] < 0):
            return 0.0, 1.0  # the wave stopped before the middle: conduction block
        slope, _ = np.polyfit(X[mid, 0], t[mid], 1)
        spread = float(np.max(t[mid]) - np.min(t[mid]))
        return 1.0 / slope, spread


def tune(slab, direction, d_f, ar, target, tol, log):
    """d_f (along) or ar (across) such that the velocity is within tol of the target: a
    bracket in log(value), closed by secant steps, or by bisection next to a conduction block
    (near the block the velocity falls steeply to zero)."""
    name = "d_f" if direction == "along" else "ar"
    val = d_f if direction == "along" else ar
    lo = hi = None  # (value, log(cv / target)); lo's error < 0 (or a block), hi's > 0
    best = None
    for _ in range(40):
        cv, _ = slab.velocity(direction, val if name == "d_f" else d_f,
                              val if name == "ar" else ar, target)
        log("  %-6s %s = %.6g: %.4f m/s (target %.4f)" % (direction, name, val, cv, target))
        err = math.log(cv / target) if cv > 0 else -math.inf
        if best is None or abs(err) < abs(best[2]):
            best = (val, cv, err)
        if abs(err) < math.log1p(tol):
            return val, cv
        if lo is not None and hi is not None and abs(math.log(hi[0] / lo[0])) < 1e-4:
            # On a coarse cloud the wave is saltatory: its velocity jumps between the values
            # the particle lattice allows (and to zero at a block), so it may have no value
            # within tol. Keep the closest conducting one, and say so.
            if best[1] <= 0:
                break
            log("  %-6s the velocity jumps across %s = %.6g (%.4f to %.4f m/s): kept %.4f m/s, "
                "%+.1f%% from the target" % (direction, name, val, math.exp(lo[1]) * target
                                             if lo[1] > -math.inf else 0.0,
                                             math.exp(hi[1]) * target, best[1],
                                             100 * (best[1] / target - 1)))
            return best[0], best[1]
        if err < 0:
            lo = (val, err)
        else:
            hi = (val, err)
        if lo is None:
            val /= 2.0
        elif hi is None:
            val *= 2.0
        elif lo[1] == -math.inf:
            val = math.sqrt(lo[0] * hi[0])
        else:  # secant in log-log inside the bracket, kept away from its ends
            u = lo[1] / (lo[1] - hi[1])
            u = min(max(u, 0.1), 0.9)
            val = lo[0] * (hi[0] / lo[0]) ** u
        if name == "ar" and val > 1.0:
            sys.exit("tune_cv: the velocity across needs ar above 1; lower --across")
    sys.exit("tune_cv: %s did not converge to within %g of %g m/s" % (name, tol, target))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--spacing", required=True, type=length, help="particle spacing, e.g. 5mm")
    p.add_argument("--neighbours", type=int, default=30, help="sph.neighbours of the scene")
    p.add_argument("--support-radius", type=length, default=0.0,
                   help="sph.support_radius instead of a neighbour count")
    p.add_argument("--kernel", default="wendland_c2")
    p.add_argument("--along", type=float, default=0.592, help="target velocity along (m/s)")
    p.add_argument("--across", type=float, default=0.237, help="target velocity across (m/s)")
    p.add_argument("--d_f", type=float, default=3e-4, help="first guess of d_f (m^2/s)")
    p.add_argument("--ar", type=float, default=0.16, help="first guess of ar")
    p.add_argument("--tol", type=float, default=0.01, help="relative tolerance on each velocity")
    p.add_argument("--ep", action="append", default=[], metavar="KEY=VALUE",
                   help="another EP parameter of the scene (e.g. tau_in=0.3ms), repeatable")
    p.add_argument("--angles", action="store_true",
                   help="then the rounded values' plane-wave velocity at 0, 30, 45, 60 and 90 "
                   "degrees to the fibres, against the continuum's sqrt(cf^2 cos^2 + ct^2 sin^2)")
    p.add_argument("--build", default="build")
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args()
    for kv in a.ep:
        if "=" not in kv:
            sys.exit("tune_cv: --ep takes KEY=VALUE, not '%s'" % kv)

    def log(line):
        print(line, flush=True)

    with tempfile.TemporaryDirectory(prefix="tune_cv-") as scratch:
        slab = Slab(a, scratch)
        d_f, ar = a.d_f, a.ar
        for _ in range(4):
            d_f, cv_f0 = tune(slab, "along", d_f, ar, a.along, a.tol, log)
            ar, cv_t = tune(slab, "across", d_f, ar, a.across, a.tol, log)
            cv_f, _ = slab.velocity("along", d_f, ar, a.along)  # ar may move the fibre wave
            log("  check  d_f = %.6g, ar = %.6g: %.4f m/s along" % (d_f, ar, cv_f))
            if abs(math.log(cv_f / a.along)) < math.log1p(a.tol):
                break
        else:
            sys.exit("tune_cv: d_f and ar did not settle together")
        # what the printed, rounded values give: near a jump they may differ
        d_r, ar_r = float("%.3g" % d_f), float("%.3g" % ar)
        cv_fr, _ = slab.velocity("along", d_r, ar_r, a.along)
        cv_tr, _ = slab.velocity("across", d_r, ar_r, a.across)
        print("spacing %g m, %s, kernel %s: %d slab runs" % (a.spacing, slab.support, a.kernel,
                                                              slab.runs))
        print("ep.d_f: %.6g m^2/s   ep.ar: %.6g   (velocities %.4f along, %.4f across, m/s)"
              % (d_f, ar, cv_f, cv_t))
        print("ep.d_f: %.3g m^2/s   ep.ar: %.3g   (velocities %.4f along, %.4f across, m/s)"
              % (d_r, ar_r, cv_fr, cv_tr))
        if a.angles:
            for deg in (0, 30, 45, 60, 90):
                cv, _ = slab.velocity(deg, d_r, ar_r, a.across)
                th = math.radians(deg)
                ref = math.hypot(a.along * math.cos(th), a.across * math.sin(th))
                print("  %2d deg to the fibres: %.4f m/s, continuum %.4f (%+.1f%%)"
                      % (deg, cv, ref, 100 * (cv / ref - 1)))


if __name__ == "__main__":
    main()
