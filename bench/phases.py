"""Where a whole `motodyn run` spends its wall time, phase by phase (issue 12's whole-process
target), from `motodyn run --timings`: one clock inside the process, so the medians leave out
the process start-up and the noise of starting it.

    cargo build --release -p motodyn-cli
    python3 bench/phases.py [N] [MOTODYN ...] [-- RUN ARGS]

Runs each binary N times (default 30), alternated, on
`run --preset paper-icem --surface dry --no-plots` (or the run arguments after `--`), the
output directory removed before each run, and prints each phase's median, ms. Needs only
Python 3's standard library.
"""

from __future__ import annotations

import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LINE = re.compile(r"^  (.+?)\s+(\d+\.\d+) ms")


def main() -> None:
    argv = sys.argv[1:]
    run_args = ["--preset", "paper-icem", "--surface", "dry", "--no-plots"]
    if "--" in argv:
        i = argv.index("--")
        argv, run_args = argv[:i], argv[i + 1:]
    n = int(argv[0]) if argv else 30
    exes = argv[1:] or [str(ROOT / "target" / "release" / "motodyn")]
    out = Path(tempfile.mkdtemp(prefix="motodyn-phases-")) / "D"
    phases: list[dict[str, list[float]]] = [{} for _ in exes]
    for _ in range(n):
        for k, exe in enumerate(exes):
            shutil.rmtree(out, ignore_errors=True)
            r = subprocess.run([exe, "run", *run_args, "--out", str(out), "--timings"],
                               capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit(f"{exe} failed (exit {r.returncode}):\n{r.stderr}")
            for line in r.stderr.splitlines():
                m = LINE.match(line)
                if m:
                    phases[k].setdefault(m.group(1), []).append(float(m.group(2)))
    shutil.rmtree(out.parent, ignore_errors=True)
    names = list(phases[0])
    print(f"median of {n} runs each, alternated, ms: motodyn run {' '.join(run_args)}")
    width = max(len(x) for x in names)
    print(" " * width + "".join(f"  {Path(e).name[-14:]:>14}" for e in exes))
    for name in names:
        cells = "".join(f"  {statistics.median(p[name]) if name in p else float('nan'):14.3f}"
                        for p in phases)
        print(f"{name:<{width}}{cells}")


if __name__ == "__main__":
    main()
