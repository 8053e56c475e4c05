#!/usr/bin/python3
"""Sensitivity analysis of a `cardiosph sweep` table: main effects, two-factor interactions,
ANOVA sums of squares and Fisher F, and linear and quadratic contrasts for three-level factors.

    tools/sensitivity.py SWEEP_DIR [--outputs lv.edv,lv.esv,...] [--report FILE.md]
                         [--figures DIR] [--title TEXT]

The model is a linear regression on orthogonal contrasts of the factors' coded levels (the
table's `coded:` columns): a two-level factor contributes its +-1 column (its main effect is
the difference of the output's means at +1 and -1), a three-level factor its linear
(-1, 0, 1) and quadratic (1, -2, 1) contrasts, and every pair of factors the products of their
columns. A term aliased with the terms before it (a fractional design confounds some
interactions) is left out and named. The sums of squares are sequential (mains first): in an
orthogonal design they do not depend on the order. F is a term's mean square over the
residual's; where the model leaves no residual degree of freedom, the two-factor interactions
are pooled as the error, as in the thesis' analysis of its saturated designs.
"""
import argparse
import csv
import math
import os
import sys

import numpy as np

DEFAULT_OUTPUTS = ["lv.edv", "lv.esv", "lv.v_max", "lv.p_ed", "lv.p_es", "lv.p_max", "lv.ef"]
LABELS = {"lv.edv": "V_ED", "lv.esv": "V_ES", "lv.v_max": "V_max", "lv.p_ed": "p_ED",
          "lv.p_es": "p_ES", "lv.p_max": "p_max", "lv.ef": "EF"}


def read_table(folder):
    """The table's ok rows: factor names, their coded levels (runs x factors), the outputs by
    name, and the number of failed runs."""
    with open(os.path.join(folder, "table.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit("sensitivity: %s/table.csv holds no run" % folder)
    factors = [k[len("coded:"):] for k in rows[0] if k.startswith("coded:")]
    ok = [r for r in rows if r["status"] == "ok"]
    coded = np.array([[float(r["coded:" + f]) for f in factors] for r in ok])
    columns = {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in ok]) for k in rows[0]
               if k not in ("run", "status", "message") and not k.startswith("coded:")
               and k not in factors}
    return factors, coded, columns, len(rows) - len(ok)


def contrasts(levels):
    """Orthogonal contrast columns of a factor from its coded levels, with their names: one
    (+-1) for two levels; linear and quadratic for three equally spaced ones; orthogonal
    polynomials beyond."""
    values = np.unique(levels)
    if len(values) < 2:
        return [], []
    if len(values) == 2:
        lo, hi = values
        return [(2 * levels - lo - hi) / (hi - lo)], [""]
    if len(values) == 3:
        idx = np.searchsorted(values, levels)
        lin = np.array([-1.0, 0.0, 1.0])[idx]
        quad = np.array([1.0, -2.0, 1.0])[idx]
        return [lin, quad], [" (linear)", " (quadratic)"]
    idx = np.searchsorted(values, levels).astype(float)
    cols, names = [], []
    basis = [np.ones_like(idx)]
    for deg in range(1, len(values)):
        c = idx ** deg
        for b in basis:  # Gram-Schmidt against the lower degrees
            c = c - (c @ b) / (b @ b) * b
        basis.append(c)
        cols.append(c / np.max(np.abs(c)))
        names.append(" (degree %d)" % deg)
    return cols, names


def model_terms(factors, coded):
    """The columns of the model: (term name, factor indices, column), mains then pairs."""
    per = [contrasts(coded[:, j]) for j in range(len(factors))]
    terms = []
    for j, (cols, names) in enumerate(per):
        for c, n in zip(cols, names):
            terms.append((factors[j] + n, (j,), c))
    for a in range(len(factors)):
        for b in range(a + 1, len(factors)):
            for ca, na in zip(*per[a]):
                for cb, nb in zip(*per[b]):
                    terms.append(("%s%s x %s%s" % (factors[a], na, factors[b], nb), (a, b),
                                  ca * cb))
    return terms


def anova(factors, coded, y):
    """Sequential sums of squares of the model's terms on y: a list of dicts (term, factors,
    df, ss, f, effect, aliased), the residual's (ss, df), and whether the error was pooled."""
    n = len(y)
    terms = model_terms(factors, coded)
    q = [np.ones(n) / math.sqrt(n)]  # the orthonormal basis so far: the mean first
    out = []
    for name, facs, col in terms:
        v = col.astype(float).copy()
        for b in q:
            v -= (v @ b) * b
        norm = np.linalg.norm(v)
        if norm < 1e-9 * max(np.linalg.norm(col), 1e-300):
            out.append(dict(term=name, factors=facs, df=0, ss=0.0, f=np.nan,
                            effect=np.nan, aliased=True))
            continue
        v /= norm
        q.append(v)
        ss = float((v @ y) ** 2)
        effect = np.nan
        if np.all(np.isin(col, (-1.0, 1.0))):  # the difference of the means at +1 and -1
            effect = float(np.mean(y[col > 0]) - np.mean(y[col < 0]))
        out.append(dict(term=name, factors=facs, df=1, ss=ss, f=np.nan, effect=effect,
                        aliased=False))
    fitted = sum((b @ y) * b for b in q)
    sse = float(np.sum((y - fitted) ** 2))
    dfe = n - len(q)
    pooled = False
    if dfe < 1:  # saturated: the two-factor interactions are the error
        inter = [t for t in out if len(t["factors"]) == 2 and t["df"]]
        sse = sum(t["ss"] for t in inter)
        dfe = len(inter)
        pooled = True
        for t in inter:
            t["pooled"] = True
    mse = sse / dfe if dfe > 0 else np.nan
    for t in out:
        if t["df"] and not t.get("pooled"):
            t["f"] = t["ss"] / mse if mse > 0 else np.inf
    return out, (sse, dfe), pooled


def factor_f(table):
    """Each factor's F from its main-effect terms (their mean square over the error's)."""
    by = {}
    for t in table:
        if len(t["factors"]) == 1 and t["df"]:
            by.setdefault(t["factors"][0], []).append(t)
    return by


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep", help="the sweep's folder (holds table.csv)")
    ap.add_argument("--outputs", default=",".join(DEFAULT_OUTPUTS),
                    help="comma-separated metric columns (default: %(default)s)")
    ap.add_argument("--report", help="write the Markdown report here (default: stdout)")
    ap.add_argument("--figures", help="write the PNG charts into this folder")
    ap.add_argument("--title", default=None, help="the report's heading")
    ap.add_argument("--keep", type=float, default=500,
                    help="F above which a factor is listed as strong (default: %(default)s)")
    a = ap.parse_args()
    factors, coded, columns, failed = read_table(a.sweep)
    outputs = [o for o in a.outputs.split(",") if o]
    missing = [o for o in outputs if o not in columns]
    if missing:
        sys.exit("sensitivity: the table has no column %s (it has: %s)" %
                 (", ".join(missing), ", ".join(sorted(columns))))
    L = ["# %s\n" % (a.title or "Sensitivity of %s" % a.sweep)]
    L.append("%d runs (%d failed, left out), %d factors: %s. Command: `/usr/bin/python3 "
             "tools/sensitivity.py %s`.\n" % (len(coded) + failed, failed, len(factors),
                                               ", ".join("`%s`" % f for f in factors),
                                               " ".join(sys.argv[1:])))
    results = {}
    for o in outputs:
        y = columns[o]
        if np.any(np.isnan(y)):
            sys.exit("sensitivity: output %s is missing in some ok runs" % o)
        results[o] = anova(factors, coded, y)
    strong = {}
    for o in outputs:
        table, (sse, dfe), pooled = results[o]
        L.append("## %s (`%s`)\n" % (LABELS.get(o, o), o))
        L.append("Error: %s with %d degrees of freedom%s.\n" %
                 ("%.4g" % sse, dfe, " (the two-factor interactions, pooled)" if pooled else
                  ""))
        L.append("| term | df | sum of squares | F | main effect |")
        L.append("|---|---|---|---|---|")
        shown = sorted([t for t in table if t["df"]], key=lambda t: -t["ss"])
        for t in shown:
            if len(t["factors"]) == 2 and not (t["f"] > 1):
                continue  # the table lists the interactions that matter
            L.append("| %s | %d | %.4g | %s | %s |" %
                     (t["term"], t["df"], t["ss"], "pooled" if t.get("pooled") else
                      "%.4g" % t["f"], "" if np.isnan(t["effect"]) else "%.4g" % t["effect"]))
        aliased = [t["term"] for t in table if t["aliased"]]
        if aliased:
            L.append("\nAliased with earlier terms, left out: %d interactions." % len(aliased))
        L.append("")
        for j, ts in factor_f(table).items():
            if any(t["f"] > a.keep for t in ts):
                strong.setdefault(factors[j], []).append(LABELS.get(o, o))
    L.append("## Strong factors (F > %g for some output)\n" % a.keep)
    if strong:
        for f, outs in sorted(strong.items(), key=lambda kv: -len(kv[1])):
            L.append("- `%s`: %s" % (f, ", ".join(outs)))
    else:
        L.append("None.")
    L.append("")
    if a.figures:
        os.makedirs(a.figures, exist_ok=True)
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(len(outputs), 1, figsize=(8, 2.2 * len(outputs)), sharex=True)
        axes = np.atleast_1d(axes)
        for ax, o in zip(axes, outputs):
            table = results[o][0]
            fs = [max((t["f"] for t in factor_f(table).get(j, []) if np.isfinite(t["f"])),
                      default=0) for j in range(len(factors))]
            ax.bar(range(len(factors)), fs, color="C0")
            ax.set_yscale("log")
            ax.axhline(a.keep, color="gray", lw=0.8)
            ax.set_ylabel("F, %s" % LABELS.get(o, o))
            ax.grid(True, axis="y", alpha=0.3)
        axes[-1].set_xticks(range(len(factors)))
        axes[-1].set_xticklabels(factors, rotation=60, ha="right", fontsize=7)
        fig.tight_layout()
        main_png = os.path.join(a.figures, "main_effects_F.png")
        fig.savefig(main_png, dpi=110)
        plt.close(fig)
        cols = min(4, len(outputs))
        rows = (len(outputs) + cols - 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.2 * rows), squeeze=False)
        for k, o in enumerate(outputs):
            ax = axes[k // cols][k % cols]
            m = np.full((len(factors), len(factors)), np.nan)
            for t in results[o][0]:
                if len(t["factors"]) == 2 and t["df"] and np.isfinite(t["f"]):
                    i, j = t["factors"]
                    m[i, j] = m[j, i] = max(np.nan_to_num(m[i, j]), t["f"])
            im = ax.imshow(np.log10(np.maximum(m, 1e-3)), cmap="viridis")
            ax.set_title("log10 F, interactions: %s" % LABELS.get(o, o), fontsize=8)
            ax.set_xticks(range(len(factors)))
            ax.set_yticks(range(len(factors)))
            ax.set_xticklabels([chr(65 + i) for i in range(len(factors))], fontsize=6)
            ax.set_yticklabels([chr(65 + i) for i in range(len(factors))], fontsize=6)
            fig.colorbar(im, ax=ax, fraction=0.046)
        for k in range(len(outputs), rows * cols):
            axes[k // cols][k % cols].axis("off")
        fig.tight_layout()
        inter_png = os.path.join(a.figures, "interactions_F.png")
        fig.savefig(inter_png, dpi=110)
        plt.close(fig)
        L.append("Letters in the interaction matrices: %s.\n" %
                 ", ".join("%s = `%s`" % (chr(65 + i), f) for i, f in enumerate(factors)))
        rel = os.path.relpath if a.report else (lambda p, start=None: p)
        base = os.path.dirname(os.path.abspath(a.report)) if a.report else None
        L.append("![F of the main effects](%s)\n" % (rel(main_png, base) if base else main_png))
        L.append("![F of the interactions](%s)\n" % (rel(inter_png, base) if base else inter_png))
    text = "\n".join(L) + "\n"
    if a.report:
        with open(a.report, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
