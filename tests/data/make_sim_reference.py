"""Regenerate ``sim_reference.json`` and ``sim_reference_rows.npz`` from the current ``simulate``.

Run ``python tests/data/make_sim_reference.py`` from the repository root only when a change of
behaviour is intended (and say so in the commit): the reference test exists to catch changes
that are not. The random run's force table (``minjerk_random/f_ext_table``) is kept from the
existing file, so that a later change of how random pushes are drawn does not move the test.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent))  # tests/ for helpers and the test module itself

from test_sim_reference import EVERY, REFERENCE, ROWS, _run  # noqa: E402

from rfp_sim.model.robot import cached_robot  # noqa: E402


def main() -> None:
    robot_of = cached_robot  # what the tests' robot_of fixture gives
    lwr = robot_of("kuka_lwr4")
    summary: dict[str, dict[str, object]] = {}
    rows: dict[str, np.ndarray] = {"minjerk_random/f_ext_table": ROWS["minjerk_random/f_ext_table"]}
    for name in sorted(REFERENCE):
        log = _run(name, lwr, robot_of)
        summary[name] = {"steps_completed": log.steps_completed,
                         "steps_planned": log.steps_planned, "diverged": log.diverged,
                         "divergence_reason": log.divergence_reason,
                         "thrown_off_reason": log.thrown_off_reason}
        for key, array in log.arrays().items():
            rows[f"{name}/{key}"] = array[::EVERY]
    (HERE / "sim_reference.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    np.savez_compressed(HERE / "sim_reference_rows.npz", **rows)


if __name__ == "__main__":
    main()
