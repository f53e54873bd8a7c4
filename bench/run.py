"""`make bench`: run every bench/bench_*.py and print each figure as a ratio against a baseline
measured in the same process. Benchmarks are never tests; nothing here asserts a time.

A bench module defines ``run(report: Report) -> None`` and calls ``report.compare(...)`` or ``report.figure(...)``.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from collections.abc import Callable
from pathlib import Path


def best_time(fn: Callable[[], object], repeat: int = 5, min_time: float = 0.2) -> float:
    """Best wall time of one call of ``fn`` (seconds), looping each trial until it lasts ``min_time``."""
    best = float("inf")
    for _ in range(repeat):
        n, t0 = 0, time.perf_counter()
        while True:
            fn()
            n += 1
            dt = time.perf_counter() - t0
            if dt >= min_time:
                break
        best = min(best, dt / n)
    return best


class Report:
    def __init__(self) -> None:
        self.rows: list[tuple[str, str]] = []

    def compare(
        self,
        name: str,
        ours_s: float,
        baseline_s: float,
        baseline: str,
        per: str = "call",
        work: float = 1.0,
    ) -> None:
        """Print ours vs baseline: time per ``per``, and the speed-up ratio baseline/ours."""
        ratio = baseline_s / ours_s if ours_s > 0 else float("inf")
        line = (
            f"{name:<52} {_fmt(ours_s / work)}/{per}  vs {baseline} {_fmt(baseline_s / work)}/{per}"
            f"  ratio {ratio:8.2f}x"
        )
        self.rows.append((name, line))
        print(line, flush=True)

    def figure(self, name: str, value: float, unit: str) -> None:
        line = f"{name:<52} {value:12.4g} {unit}"
        self.rows.append((name, line))
        print(line, flush=True)


def _fmt(seconds: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)):
        if seconds >= scale:
            return f"{seconds / scale:8.3f} {unit}"
    return f"{seconds / 1e-9:8.3f} ns"


def main(argv: list[str]) -> int:
    here = Path(__file__).resolve().parent
    only = set(argv)
    report = Report()
    for path in sorted(here.glob("bench_*.py")):
        if only and path.stem not in only:
            continue
        print(f"== {path.stem}", flush=True)
        spec = importlib.util.spec_from_file_location(path.stem, path)
        assert spec and spec.loader
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        mod.run(report)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
