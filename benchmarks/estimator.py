"""Speed and memory of the estimator on a one-hour, 100-Hz recording.

Writes the demo generator's recording (with a pressure channel) as CSV, then
times, interleaved and repeated, (a) ``pandas.read_csv`` of that file alone
and (b) the full analysis, reading included (``read_recording`` + ``analyze``),
and prints the ratio of the medians (target ≤ 1.5). The peak memory of (b) is
measured separately with tracemalloc (Python and numpy allocations, not the
interpreter itself) and compared with the file size (target below 10×).

Run:  .venv/bin/python -m benchmarks.estimator [--repeats 11]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import tracemalloc

# Run as a script, this file's directory would come first on the path and its name would
# hide the estimator package.
if sys.path and os.path.abspath(sys.path[0]) == os.path.dirname(os.path.abspath(__file__)):
    sys.path.pop(0)

import pandas as pd

from estimator import Geometry, analyze, read_recording
from estimator.synthetic import DemoParameters, synthesize, write_recording

# Twelve 180-s holds (50/80/100/120 mmHg three times) with 105-s pauses after a 60-s lead:
# exactly one hour.
HOUR = DemoParameters(
    pressures_mmhg=(50.0, 80.0, 100.0, 120.0) * 3,
    hold_s=180.0,
    pause_s=105.0,
    lead_s=60.0,
    sampling_hz=100.0,
)
GEOMETRY = Geometry.from_inputs(circumference_mm=565.5, r0_mm=60.0)


def read_only(path: str) -> None:
    pd.read_csv(path)


def full_analysis(path: str) -> None:
    analyze(read_recording(path), GEOMETRY)


def timed(action, path: str) -> float:
    start = time.perf_counter()
    action(path)
    return time.perf_counter() - start


def peak_bytes(action, path: str) -> int:
    tracemalloc.start()
    try:
        action(path)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # A median of 11: on a shared virtual machine a median of 5 moved the ratio by ±0.1.
    parser.add_argument("--repeats", type=int, default=11)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        path = os.path.join(directory, "hour.csv")
        recording = synthesize(HOUR)
        write_recording(recording, path, HOUR)
        size = os.path.getsize(path)
        print(
            f"recording: {recording.samples} samples, {recording.duration_s:.0f} s, "
            f"{size / 1e6:.1f} MB CSV"
        )
        full_analysis(path)  # warm-up: imports, caches
        reads, fulls = [], []
        for _ in range(args.repeats):
            reads.append(timed(read_only, path))
            fulls.append(timed(full_analysis, path))
        a, b = statistics.median(reads), statistics.median(fulls)
        print(f"(a) pandas.read_csv:              median {a * 1e3:7.1f} ms")
        print(f"(b) read_recording + analyze:      median {b * 1e3:7.1f} ms")
        print(f"ratio b/a: {b / a:.2f}  (target ≤ 1.5)")
        peak = peak_bytes(full_analysis, path)
        print(
            f"peak memory of (b), tracemalloc: {peak / 1e6:.1f} MB = {peak / size:.1f}× the "
            "file size  (target below 10×)"
        )


if __name__ == "__main__":
    main()
