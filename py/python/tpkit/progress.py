"""Progress of long native work (the full-grid stream, cross sampling, searches, batches) in
Python: a tqdm bar when tqdm is installed, else a line on stderr (``progress=True``)."""
from __future__ import annotations

import sys
import time
from typing import Optional


class ProgressReporter:
    """Receives the native progress reports ``(stage, done, total, unit)`` and shows them.

    Parameters
    ----------
    stream : file-like, optional
        Where the plain line goes when tqdm is not installed (default ``sys.stderr``).
    """

    def __init__(self, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.stage: Optional[str] = None
        self.bar = None
        self.last = 0.0
        self.done = 0
        self.unit = ""
        try:
            import tqdm  # noqa: F401

            self.tqdm = True
        except ImportError:
            self.tqdm = False

    def __call__(self, stage: str, done: int, total: Optional[int], unit: str) -> None:
        """Shows one report (a new stage starts a new bar or line)."""
        if stage != self.stage:
            self.close()
            self.stage, self.unit = stage, unit
            if self.tqdm:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit=f" {unit}", desc=f"tpkit: {stage}", file=self.stream)
        self.done = done
        if self.bar is not None:
            if total is not None and self.bar.total != total:
                self.bar.total = total
            self.bar.update(done - self.bar.n)
            return
        now = time.monotonic()
        if now - self.last >= 1.0 or (total is not None and done >= total):
            self.last = now
            of = "" if total is None else f" of {total}"
            print(f"\rtpkit: {stage}: {done}{of} {unit}", end="", file=self.stream, flush=True)

    def close(self) -> None:
        """Ends the current stage's bar or line."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        elif self.stage is not None:
            print(f"\rtpkit: {self.stage}: {self.done} {self.unit}, done", file=self.stream, flush=True)
        self.stage = None


__all__ = ["ProgressReporter"]
