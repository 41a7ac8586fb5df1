"""Start-up time of the command line, measured beside ``python -c "import numpy"``.

Each command runs in a fresh interpreter; the commands are interleaved round by round so that
both see the same machine load, and the best wall time of ``--repeats`` rounds is reported with
the ratio to NumPy's import. ``rfp-sim --help`` builds every sub-command's parser, so its ratio
says whether a heavy layer (MuJoCo, SciPy, CasADi, python-control) is imported at start-up.
``python -m rfp_sim.scenarios.impulse --help`` is measured too (the scenarios' own entry point).

Run ``python benchmarks/startup.py --json`` for one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

COMMANDS = {
    "import numpy": [sys.executable, "-c", "import numpy"],
    "rfp-sim --help": [sys.executable, "-m", "rfp_sim.cli", "--help"],
    "rfp-sim robots": [sys.executable, "-m", "rfp_sim.cli", "robots"],
    "python -m rfp_sim.scenarios.impulse --help": [sys.executable, "-m", "rfp_sim.scenarios.impulse", "--help"],
}
#: The command that the others are divided by.
REFERENCE = "import numpy"


def wall_time_s(cmd: list[str]) -> float:
    """Wall time [s] of one run of ``cmd`` (output discarded; a failure raises)."""
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeats", type=int, default=7, help="rounds (default 7)")
    args = parser.parse_args()

    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(args.repeats):
        for name, cmd in COMMANDS.items():
            times[name].append(wall_time_s(cmd))
    best = {name: min(ts) for name, ts in times.items()}
    report = {
        "repeats": args.repeats,
        "best_s": best,
        "ratio_to_numpy": {name: best[name] / best[REFERENCE] for name in COMMANDS},
        "target_ratio_help": 3.0,
    }
    if args.json:
        print(json.dumps(report))
        return
    for name in COMMANDS:
        print(f"{name:<36} {best[name]:7.3f} s  {report['ratio_to_numpy'][name]:5.2f}× numpy")


if __name__ == "__main__":
    main()
