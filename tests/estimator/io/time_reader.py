"""Time ``read_recording`` against a bare ``pandas.read_csv`` of the same 1-hour file.

Run: ``.venv/bin/python -m tests.estimator.io.time_reader [--repeats N]``. It writes a
1-hour, 100 Hz, 3-column CSV (360 000 rows) to a temporary folder, reads it
alternately both ways and prints the best wall-clock and CPU times (CPU
time is steadier on a busy machine), their ratios, and the peak memory
traced during one read relative to the file size.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd

from estimator.io import read_recording

RATE_HZ = 100.0
DURATION_S = 3600.0


def write_hour_csv(path: Path) -> Path:
    """Four holds (50, 80, 100, 120 mmHg) repeated, with an arterial pulse and gauge noise."""
    t_s = np.arange(round(DURATION_S * RATE_HZ)) / RATE_HZ
    phase = t_s % 300.0
    level = np.array([50.0, 80.0, 100.0, 120.0])[(t_s // 300.0).astype(int) % 4]
    rise = np.clip((phase - 60.0) / 5.0, 0, 1) - np.clip((phase - 240.0) / 5.0, 0, 1)
    pressure = level * rise
    rng = np.random.default_rng(0)
    circumference = (
        400.0
        - 0.08 * pressure
        + 0.1 * np.sin(2 * np.pi * 1.2 * t_s)
        + rng.normal(0.0, 0.01, t_s.size)
    )
    frame = pd.DataFrame(
        {"Time [s]": t_s, "Circumference [mm]": circumference, "Pressure [mmHg]": pressure}
    )
    frame.to_csv(path, index=False, float_format="%.4f")
    return path


def best_of(repeats: int, path: Path) -> dict[str, tuple[float, float]]:
    """Best wall-clock and CPU seconds of each way of reading, run alternately."""
    ways = {"read_recording": lambda: read_recording(path), "bare": lambda: pd.read_csv(path)}
    best = {name: (float("inf"), float("inf")) for name in ways}
    for _ in range(repeats):
        for name, read in ways.items():
            wall, cpu = time.perf_counter(), time.process_time()
            read()
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    return best


def traced_peak_bytes(path: Path) -> int:
    tracemalloc.start()
    read_recording(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = write_hour_csv(Path(folder) / "hour.csv")
        size = path.stat().st_size
        best = best_of(args.repeats, path)
        peak = traced_peak_bytes(path)
    (reader_wall, reader_cpu), (bare_wall, bare_cpu) = best["read_recording"], best["bare"]
    print(f"file: {size / 1e6:.1f} MB, {round(DURATION_S * RATE_HZ)} rows x 3 columns")
    print(f"read_recording: {reader_wall * 1e3:.1f} ms wall, {reader_cpu * 1e3:.1f} ms CPU")
    print(f"bare read_csv:  {bare_wall * 1e3:.1f} ms wall, {bare_cpu * 1e3:.1f} ms CPU")
    print(f"ratio: {reader_wall / bare_wall:.2f} wall, {reader_cpu / bare_cpu:.2f} CPU")
    print(f"peak traced memory of one read: {peak / 1e6:.1f} MB = {peak / size:.1f} x file size")


if __name__ == "__main__":
    main()
