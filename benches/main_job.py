"""The main job's wall time, phase by phase, for one or more builds run in turn.

    cargo build --release && cp target/release/tpkit /tmp/tpkit-after
    python benches/main_job.py --runs 20 /tmp/tpkit-before /tmp/tpkit-after

Each round runs every given ``tpkit`` binary once (``tpkit wing`` on its built-in defaults, into a
fresh output directory), so that a busy or noisy host slows the builds alike; the figures are
ranges and medians over the rounds, read from each run's report.json:

* ``total``: the report's total (transformation, hull, LMIs, closed loop and guarantee; the
  figures are written after it);
* ``probes``: the decay-rate search's margin probes, summed (one after the other);
* ``final``: the longest final design (the controller's and the observer's run side by side);
* ``after LMIs``: the total less the transformation, hull and LMI stages (the closed-loop runs and
  the guarantee, side by side);
* ``guarantee``: the guarantee's own time (both certificates done), and each certificate's
  alone (``ellipsoid``, ``L2 gain``; they run side by side, one closed-loop run after each).

The designs' results are printed from each build's first run (input bound μ, certified scale of
x(0), L2 gain) so that a change that moves them is seen beside the times. Needs only the standard
library.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def run_once(binary: str) -> dict:
    """Run ``binary wing`` once into a fresh directory and return the figures of its report.

    Parameters
    ----------
    binary : str
        Path of a ``tpkit`` executable.

    Returns
    -------
    dict
        The phase times (seconds) and the results that must not move.
    """
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([binary, "wing", "--out", out], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        with open(os.path.join(out, "report.json")) as f:
            r = json.load(f)
    t = r["timings"]
    steps = r["lmi"]["search"]["steps"]
    g = r["guarantee"] or {}
    return {
        "total": t["total"],
        "probes": sum(s["seconds"] for s in steps if s["kind"] == "Margin"),
        "final": max(s["seconds"] for s in steps if s["kind"] == "Design"),
        "after LMIs": t["total"] - t["lmi"] - t["transform"] - t["hull"],
        "guarantee": g.get("seconds", float("nan")),
        "ellipsoid": g.get("ellipsoid_seconds", float("nan")),
        "L2 gain": g.get("l2_gain_seconds", float("nan")),
        "results": (r["lmi"]["controller"]["bound"], g.get("certified_scale"), g.get("l2_gain")),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("binaries", nargs="+", help="tpkit executables, run in turn each round")
    ap.add_argument("--runs", type=int, default=10, help="rounds (default 10)")
    a = ap.parse_args()
    if a.runs < 1:
        ap.error("--runs must be at least 1")
    runs: dict[str, list[dict]] = {b: [] for b in a.binaries}
    for _ in range(a.runs):
        for b in a.binaries:
            runs[b].append(run_once(b))
    for b, rs in runs.items():
        print(f"{b}  (μ, scale, γ) = {rs[0]['results']}")
        for key in ("total", "probes", "final", "after LMIs", "guarantee", "ellipsoid", "L2 gain"):
            v = sorted(r[key] for r in rs)
            print(f"  {key:<10} {v[0]:.3f}–{v[-1]:.3f} s, median {statistics.median(v):.3f} s")
        moved = {r["results"] for r in rs} - {rs[0]["results"]}
        if moved:
            print(f"  results moved between runs: {sorted(moved)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
