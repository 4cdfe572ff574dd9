"""How long ``eventdc --help`` and ``eventdc --version`` take to start, in fresh processes.

    .venv/bin/python benchmarks/cli_startup.py [--runs 7]

Each command runs ``--runs`` times as ``python -m eventdc ...`` (the ``eventdc`` script does the same
import); the median and the range of the wall times are printed, with the machine's load average
(a busy machine shifts every number). The target (issue 21) is under one second each. A command
that runs (e.g. ``eventdc train``) then imports what it needs: torch alone takes seconds.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

COMMANDS = (["--help"], ["--version"], ["train", "--help"])


def wall_times(argv: list[str], runs: int) -> list[float]:
    times = []
    for _ in range(runs):
        tic = time.perf_counter()
        subprocess.run([sys.executable, "-m", "eventdc", *argv], check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - tic)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="runs per command (the median is reported)")
    args = parser.parse_args()
    from eventdc.runtime.device import cpu_name  # here: torch's import is not what this script times

    print(f"{cpu_name()}, load average "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print("| command | median (s) | min (s) | max (s) |\n|---|---|---|---|")
    for argv in COMMANDS:
        t = wall_times(argv, args.runs)
        print(f"| eventdc {' '.join(argv)} | {statistics.median(t):.3f} | {min(t):.3f} | {max(t):.3f} |")


if __name__ == "__main__":
    main()
