"""Read one file in a child process under a memory cap, and say how it ended.

    python -m tests.fuzz.probe FILE [CAP_MB]

Prints one JSON line: {"outcome": "recording"|"refused"|"crashed", "message": ..., "peak_mb": ...}.
The cap is RLIMIT_AS, so a reader that tries to take more than it fails inside the child
(reported as "crashed" with a MemoryError) instead of taking the machine down.
"""

from __future__ import annotations

import json
import resource
import sys
import traceback


def peak_resident_mb() -> float:
    """This process's own high-water mark (ru_maxrss would carry the parent's over exec)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmHWM in /proc/self/status")


def main() -> None:
    path = sys.argv[1]
    cap_mb = int(sys.argv[2]) if len(sys.argv) > 2 else 1024
    resource.setrlimit(resource.RLIMIT_AS, (cap_mb * 1024**2, cap_mb * 1024**2))
    from estimator.errors import EstimatorError
    from estimator.io import read_recording

    try:
        recording = read_recording(path)
        outcome, message = "recording", f"{recording.t_s.size} samples"
    except EstimatorError as refusal:
        outcome, message = "refused", str(refusal)
    except BaseException:  # the point of the probe: anything else is a finding
        outcome, message = "crashed", traceback.format_exc(limit=3)
    peak_mb = peak_resident_mb()
    print(json.dumps({"outcome": outcome, "message": message, "peak_mb": peak_mb}))


if __name__ == "__main__":
    main()
