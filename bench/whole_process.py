"""Wall time of whole `motodyn` processes (issue 12's whole-process targets).

    cargo build --release -p motodyn-cli
    python3 bench/whole_process.py [N] [MOTODYN]

Runs, alternated N times each (default 20): `motodyn --version` (the process start-up),
`motodyn run --preset paper-icem --surface dry --no-plots --out D` and the same with the
figures, the output directory removed before each run. Prints the median and the minimum of
each and the run's time beyond the start-up. Needs only Python 3's standard library.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    exe = sys.argv[2] if len(sys.argv) > 2 else str(ROOT / "target" / "release" / "motodyn")
    out = Path(tempfile.mkdtemp(prefix="motodyn-whole-")) / "D"
    run = [exe, "run", "--preset", "paper-icem", "--surface", "dry", "--out", str(out)]
    cases = {
        "motodyn --version (start-up)": [exe, "--version"],
        "run --no-plots": run + ["--no-plots"],
        "run with the figures": run,
    }
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(n):
        for name, cmd in cases.items():
            shutil.rmtree(out, ignore_errors=True)
            t = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            times[name].append(time.perf_counter() - t)
    shutil.rmtree(out.parent, ignore_errors=True)
    start = statistics.median(times["motodyn --version (start-up)"])
    print(f"{n} processes each, alternated; {exe}")
    for name, ts in times.items():
        med = statistics.median(ts)
        beyond = "" if name.startswith("motodyn --version") else \
            f", {1000 * (med - start):.1f} ms beyond the start-up"
        print(f"  {name:30s} median {1000 * med:6.1f} ms, minimum {1000 * min(ts):6.1f} ms{beyond}")


if __name__ == "__main__":
    main()
