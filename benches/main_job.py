"""The main job's wall time, phase by phase, for one or more builds run in turn.

    cargo build --release && cp target/release/tpkit /tmp/tpkit-after
    python benches/main_job.py --runs 20 /tmp/tpkit-before /tmp/tpkit-after

(``/tmp/tpkit-before`` built the same way at another commit, e.g. in a ``git worktree``.)

Each round runs every given ``tpkit`` binary once (``tpkit wing`` on its built-in defaults, into a
fresh output directory), so that a busy or noisy host slows the builds alike; the figures are
ranges and medians over the rounds, read from each run's report.json:

* ``wall``: the process from its start to its exit, figures and report written (timed here);
* ``total``: the report's total (transformation, hull, LMIs, closed loop and guarantee; the
  figures are written after it);
* ``probes``: the decay-rate search's margin probes, summed (one after the other);
* ``final``: the longest final design (the controller's and the observer's run side by side);
* ``after LMIs``: the total less the transformation, hull and LMI stages (the closed-loop runs and
  the guarantee, side by side);
* ``guarantee``: the guarantee's own time (both certificates done), and each certificate's
  alone (``ellipsoid``, ``L2 gain``; they run side by side, one closed-loop run after each).

The designs' results are printed from each build's first run (input bound μ, certified scale of
x(0), L2 gain) so that a change that moves them is seen beside the times. With more than one
binary, each later one's ``wall`` and ``total`` are also given as ratios to the first's in the
same round (range and median): the figure a busy host moves least. A report without a phase
(an older build's) shows it as nan. Needs only the standard library.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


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
        start = time.perf_counter()
        subprocess.run([binary, "wing", "--out", out], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        wall = time.perf_counter() - start
        with open(os.path.join(out, "report.json")) as f:
            r = json.load(f)
    nan = float("nan")
    t = r["timings"]
    steps = (r["lmi"].get("search") or {}).get("steps", [])
    g = r.get("guarantee") or {}
    return {
        "wall": wall,
        "total": t["total"],
        "probes": sum(s["seconds"] for s in steps if s["kind"] == "Margin") if steps else nan,
        "final": max((s["seconds"] for s in steps if s["kind"] == "Design"), default=nan),
        "after LMIs": t["total"] - t["lmi"] - t["transform"] - t["hull"],
        "guarantee": g.get("seconds", nan),
        "ellipsoid": g.get("ellipsoid_seconds", nan),
        "L2 gain": g.get("l2_gain_seconds", nan),
        "results": ((r["lmi"].get("controller") or {}).get("bound"), g.get("certified_scale"), g.get("l2_gain")),
    }


def span(values: list[float]) -> str:
    """``lo–hi, median m`` of ``values`` (nan when the reports lack the figure)."""
    v = sorted(values)
    return f"{v[0]:.3f}–{v[-1]:.3f}, median {statistics.median(v):.3f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("binaries", nargs="+", help="tpkit executables, run in turn each round")
    ap.add_argument("--runs", type=int, default=10, help="rounds (default 10)")
    a = ap.parse_args()
    if a.runs < 1:
        ap.error("--runs must be at least 1")
    # By position, so that one binary given twice (a noise check) is two columns.
    runs: list[list[dict]] = [[] for _ in a.binaries]
    for _ in range(a.runs):
        for b, rs in zip(a.binaries, runs):
            rs.append(run_once(b))
    for b, rs in zip(a.binaries, runs):
        print(f"{b}  (μ, scale, γ) = {rs[0]['results']}")
        for key in ("wall", "total", "probes", "final", "after LMIs", "guarantee", "ellipsoid", "L2 gain"):
            print(f"  {key:<10} {span([r[key] for r in rs])} s")
        moved = {r["results"] for r in rs} - {rs[0]["results"]}
        if moved:
            print(f"  results moved between runs: {sorted(moved)}")
    for b, rs in zip(a.binaries[1:], runs[1:]):
        for key in ("wall", "total"):
            ratios = [r[key] / f[key] for r, f in zip(rs, runs[0])]
            print(f"{b} / {a.binaries[0]}, {key} round by round: {span(ratios)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
