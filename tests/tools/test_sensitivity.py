#!/usr/bin/python3
"""tools/sensitivity.py against ANOVAs worked by hand (the arithmetic is in the comments), and
its command line on a table written here."""
import csv
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import sensitivity  # noqa: E402

# A 2^3 full factorial in Yates order (A changes fastest): (A, B, C) coded -1/+1.
CODED = np.array([[a, b, c] for c in (-1, 1) for b in (-1, 1) for a in (-1, 1)], float)
Y = np.array([10, 14, 11, 17, 12, 16, 14, 21], float)


class TwoLevel(unittest.TestCase):
    def test_by_hand(self):
        # Contrasts (sum of sign * y): A = 4 + 6 + 4 + 7 = 21, B = 63 - 52 = 11, C = 11,
        # AB = 5, AC = 1, BC = 3, ABC = 1; SS = contrast^2 / 8; the main effect is
        # contrast / 4. The model (mains and pairs) leaves ABC as the error: SS 0.125, 1 df.
        table, (sse, dfe), pooled = sensitivity.anova(["A", "B", "C"], CODED, Y)
        by = {t["term"]: t for t in table}
        expect = {"A": 55.125, "B": 15.125, "C": 15.125, "A x B": 3.125, "A x C": 0.125,
                  "B x C": 1.125}
        for term, ss in expect.items():
            self.assertAlmostEqual(by[term]["ss"], ss, places=10, msg=term)
            self.assertAlmostEqual(by[term]["f"], ss / 0.125, places=7, msg=term)
        self.assertAlmostEqual(by["A"]["effect"], 5.25, places=12)
        self.assertAlmostEqual(by["B"]["effect"], 2.75, places=12)
        self.assertAlmostEqual(sse, 0.125, places=10)
        self.assertEqual(dfe, 1)
        self.assertFalse(pooled)
        # the parts add up to the total: 1743 - 8 * 14.375^2 = 89.875
        self.assertAlmostEqual(sum(t["ss"] for t in table) + sse, 89.875, places=9)

    def test_half_fraction_aliases(self):
        # 2^(3-1) with C = AB: the pairs alias the mains (AB with C, AC with B, BC with A);
        # with three mains and no residual, the error is the (empty) pool.
        half = CODED[CODED[:, 2] == CODED[:, 0] * CODED[:, 1]]
        y = Y[:4]
        table, (sse, dfe), pooled = sensitivity.anova(["A", "B", "C"], half, y)
        aliased = sorted(t["term"] for t in table if t["aliased"])
        self.assertEqual(aliased, ["A x B", "A x C", "B x C"])
        self.assertTrue(pooled)


class ThreeLevel(unittest.TestCase):
    def test_contrasts_by_hand(self):
        # A 3^2 full factorial with y(a, b) = (a + 1)^2 + b, a, b = 0, 1, 2 (a fastest).
        # Linear (-1, 0, 1): sum over runs of L_a y = 3 * (9 - 1) = 24, sum L^2 = 6, SS 96;
        # quadratic (1, -2, 1): 3 * (1 - 8 + 9) = 6, sum Q^2 = 18, SS 2. B: linear 3 * 2 = 6,
        # SS 6; quadratic 0.
        coded = np.array([[a, b] for b in range(3) for a in range(3)], float)
        y = np.array([(a + 1) ** 2 + b for b in range(3) for a in range(3)], float)
        table = {t["term"]: t for t in sensitivity.anova(["A", "B"], coded, y)[0]}
        self.assertAlmostEqual(table["A (linear)"]["ss"], 96, places=9)
        self.assertAlmostEqual(table["A (quadratic)"]["ss"], 2, places=9)
        self.assertAlmostEqual(table["B (linear)"]["ss"], 6, places=9)
        self.assertAlmostEqual(table["B (quadratic)"]["ss"], 0, places=9)


class CommandLine(unittest.TestCase):
    def test_report(self):
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "table.csv"), "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["run", "status", "exit_code", "wall_seconds", "wk.R_p",
                            "coded:wk.R_p", "sarcomere.sigma0", "coded:sarcomere.sigma0",
                            "lv.ef", "message"])
                for r, (a, b, _) in enumerate(CODED[:4]):
                    w.writerow([r, "ok", 0, 1, "x", a, "y", b, Y[r], ""])
                w.writerow([4, "failed", 1, 0, "x", 1, "y", 1, "", "bad"])
            out = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tools", "sensitivity.py"),
                                  d, "--outputs", "lv.ef", "--figures", os.path.join(d, "fig"),
                                  "--report", os.path.join(d, "r.md")],
                                 capture_output=True, text=True)
            self.assertEqual(out.returncode, 0, out.stderr)
            with open(os.path.join(d, "r.md")) as f:
                text = f.read()
            self.assertIn("5 runs (1 failed, left out)", text)
            self.assertIn("| wk.R_p | 1 |", text)
            self.assertTrue(os.path.getsize(os.path.join(d, "fig", "main_effects_F.png")) > 0)


if __name__ == "__main__":
    unittest.main()
