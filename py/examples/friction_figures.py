"""Reproduce the paper's friction figures (Figs. 1 and 2) from Python.

Usage: python py/examples/friction_figures.py [OUT_DIR]

Transforms the Coulomb, Stribeck and LuGre models with tpkit, builds the SNNN, CNO and IRNO hulls,
prints their vertex counts, and plots the weighting functions with matplotlib when it is installed
(otherwise the weights are written as CSV files next to where the figures would go).
"""
import sys
from pathlib import Path

import numpy as np

import tpkit

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/friction-py")
out.mkdir(parents=True, exist_ok=True)

cases = {
    "fig1_coulomb": (tpkit.models.coulomb(), [(-1.0, 1.0)], 2000, ["snnn", "cno", "irno"]),
    "fig2abc_stribeck": (tpkit.models.stribeck("rational"), [(-1.0, 1.0)], 2000, ["snnn", "cno", "irno"]),
    "fig2d_lugre": (tpkit.models.lugre(), [(-1.0, 1.0), (-1e-4, 1e-4)], [400, 41], ["cno"]),
}

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None

for name, (model, domain, grid, kinds) in cases.items():
    tp = tpkit.transform(model, domain, grid)
    print(f"{name}: ranks {tp.ranks}, singular values {[np.round(s, 6).tolist() for s in tp.singular_values]}")
    panels = []
    for kind in kinds:
        cvx = tpkit.hull(tp, kind)
        d = cvx.hull_report
        print(f"  {kind.upper():5s}: vertices {cvx.ranks}, SN error {max(x.sn_error for x in d):.1e}, min weight {min(x.min_entry for x in d):.1e}")
        for n in range(len(domain)):
            panels.append((f"{kind.upper()} in p{n}", cvx.grid_points(n), cvx.weights(n)))
    if plt is not None:
        fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.2), squeeze=False)
        for ax, (title, x, w) in zip(axes[0], panels):
            ax.plot(x, w)
            ax.set_title(title)
            ax.set_xlabel("parameter")
            ax.set_ylabel("w")
        fig.tight_layout()
        fig.savefig(out / f"{name}.png")
        plt.close(fig)
        print(f"  wrote {out / (name + '.png')}")
    else:
        for i, (title, x, w) in enumerate(panels):
            path = out / f"{name}_{i}.csv"
            np.savetxt(path, np.column_stack([x, w]), delimiter=",", header=f"{title}: parameter, weights")
            print(f"  wrote {path} (matplotlib not installed)")
