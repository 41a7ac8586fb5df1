"""The study table as an analyst reads it: units in the Parquet schema, a failure category, and
the failure-rate figure drawn per direction.

Two hand-made plans (a held pose and a minimum-jerk motion) under the paper's impulse swept
over two directions and two peaks. Units and categories are checked against a table written
here and against the quantities recomputed here (the push's peak in newtons, the simulated
errors in metres, the failure step by a plain scan of the simulated log); the figure's bars
against the failure rates counted here from the Parquet rows.
"""

from __future__ import annotations

import json
import math

import matplotlib.pyplot as plt
import numpy as np
import pyarrow as pa
import pyarrow.csv
import pyarrow.parquet as pq
import pytest
from helpers.trajectories import Q_START, hold, min_jerk
from PIL import Image
from scipy.stats import binomtest

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim import simulate
from rfp_sim.sim.failure import FAILURE_KINDS, FailureCriteria
from rfp_sim.study import run_study
from rfp_sim.study.plots import DPI, RatesAlong, failure_rate_figure
from rfp_sim.study.summary import rates_along

ANGLES = (0.0, 90.0)
PEAKS = (150.0, 300.0)

#: The unit of every column, written out here ("1": dimensionless, "": not a quantity).
UNITS = {"study": "", "key": "", "trajectory": "", "setting": "", "replicate": "", "seed": "",
         "disturbance": "", "peak": "N", "direction": "deg", "center": "s", "width": "s²",
         "failed": "", "failure_kind": "",
         "failure_reason": "", "failure_time_s": "s", "diverged": "", "steps_completed": "1",
         "saturated_pct": "%", "max_err_ee_m": "m", "rms_err_ee_m": "m",
         "max_err_joint_rad": "rad", "min_margin_exact_n": "N", "min_margin_pinv_n": "N",
         "max_f_ext_n": "N", "time_outside_exact_s": "s", "margin_at_first_saturation_n": "N",
         "predicted_onset_n": "N", "predicted_onset_flags": "", "predicted_onset_reason": "",
         "measured_onset_n": "N"}


@pytest.fixture(scope="module")
def study(lwr, tmp_path_factory):
    folder = tmp_path_factory.mktemp("table")
    plans = {"held": hold(lwr, Q_START, 1.0), "minjerk": min_jerk(lwr)}
    files = [str(traj.save(folder / f"{name}.npz")) for name, traj in plans.items()]
    run_study(out=folder / "out", trajectories=files, disturbance="impulse",
              sweep={"direction": ANGLES, "peak": PEAKS})
    return folder / "out", plans


def _first_failure(log, criteria: FailureCriteria) -> tuple[int, str] | None:
    """(step, kind) of the first failure by a plain scan of the log's steps."""
    need = math.ceil(criteria.max_saturated_s / log.dt_s - 1e-9)
    streak = 0
    for k in range(log.steps_completed):
        streak = streak + 1 if log.saturated[k].any() else 0
        if not log.err_ee_m[k] <= criteria.max_err_ee_m:
            return k, "tracking"
        if streak >= need:
            return k, "saturated"
    if log.diverged:
        return log.steps_completed, "diverged"
    if log.thrown_off:
        return log.steps_completed, "thrown_off"
    return None


def test_every_column_has_its_unit_in_the_parquet_schema(study):
    out, _ = study
    schema = pq.read_table(out / "episodes.parquet").schema
    assert {f.name: (f.metadata or {}).get(b"unit", b"?").decode() for f in schema} == UNITS


def test_the_quantities_are_in_their_units(lwr, study):
    """The peak column is the push's peak in N (the largest force the arm felt when nothing cut
    the run short), direction in degrees, errors in metres and failure times in seconds of
    the simulated episode."""
    out, plans = study
    rows = pq.read_table(out / "episodes.parquet").to_pylist()
    assert sorted({r["direction"] for r in rows}) == list(ANGLES)  # deg, not rad
    criteria = FailureCriteria()
    for row in rows:
        traj: Trajectory = plans[row["trajectory"]]
        push = DisturbanceSpec("impulse", {"peak": row["peak"], "direction": row["direction"]}
                               ).draw(np.random.default_rng(row["seed"]), traj.duration)
        log = simulate(lwr, traj, default_controller(lwr), push)
        found = _first_failure(log, criteria)
        assert row["failed"] == (found is not None)
        if found is None:
            # same process and code path, but the study's loop is built separately: 1e-9
            # relative leaves room for a different summation order
            assert row["max_f_ext_n"] == pytest.approx(row["peak"], rel=1e-6)  # sampled peak
            assert row["max_err_ee_m"] == pytest.approx(float(log.err_ee_m.max()), rel=1e-9)
            assert row["max_err_joint_rad"] == pytest.approx(float(log.err_joint_rad.max()),
                                                             rel=1e-9)
            assert math.isnan(row["failure_time_s"]) and row["failure_kind"] == "none"
        else:
            step, kind = found
            assert row["failure_time_s"] == pytest.approx(step * log.dt_s, abs=1e-12)
            assert row["failure_kind"] == kind
        assert 0.0 <= row["saturated_pct"] <= 100.0
    assert {r["failure_kind"] for r in rows} >= {"none", "tracking"}  # the sweep has both


def test_failure_kind_is_a_category_of_every_kind(study):
    out, _ = study
    table = pq.read_table(out / "episodes.parquet")
    column = table.column("failure_kind")
    assert pa.types.is_dictionary(column.type)  # a pandas category on to_pandas()
    assert column.chunk(0).dictionary.to_pylist() == list(FAILURE_KINDS)
    assert set(FAILURE_KINDS) >= {"none", "tracking", "saturated", "thrown_off", "diverged"}
    csv = pyarrow.csv.read_csv(out / "episodes.csv")
    assert csv.column("failure_kind").to_pylist() == column.to_pylist()
    failed = table.column("failed").to_pylist()
    assert [k != "none" for k in column.to_pylist()] == failed


def _rates_from_rows(rows: list[dict]) -> dict[str, list[float]]:
    """Per plan, the failed share of its episodes at each direction of ANGLES."""
    out: dict[str, list[float]] = {}
    for label in dict.fromkeys(r["trajectory"] for r in rows):
        out[label] = []
        for angle in ANGLES:
            mine = [r["failed"] for r in rows if r["trajectory"] == label
                    and r["direction"] == angle]
            out[label].append(sum(mine) / len(mine))
    return out


def test_failure_rate_figure_shows_the_rates_per_direction(study):
    out, _ = study
    rows = pq.read_table(out / "episodes.parquet").to_pylist()
    expected = _rates_from_rows(rows)
    assert any(len(set(rates)) > 1 for rates in expected.values())  # directions differ
    written = json.loads((out / "summary.json").read_text())
    along = written["failure_rate_along"]
    assert along["axis"] == "direction" and along["unit"] == "deg"
    for label, rates in expected.items():
        assert along["per_trajectory"][label]["direction"] == list(ANGLES)
        assert along["per_trajectory"][label]["failure_rate"] == pytest.approx(rates, abs=1e-12)
    fig = failure_rate_figure(written["per_trajectory"],
                              RatesAlong(along["axis"], along["unit"], along["per_trajectory"]))
    panels = [ax for ax in fig.axes if ax.patches]
    assert len(panels) == len(expected)
    assert len({ax.get_ylim() for ax in panels}) == 1  # one scale for every plan
    assert fig.legends and fig.legends[0].get_texts()
    for ax, (label, rates) in zip(panels, expected.items(), strict=True):
        heights = [p.get_height() for p in ax.patches if p.get_gid() == f"{label}/failure_rate"]
        assert heights == pytest.approx([100 * r for r in rates], abs=1e-9)
        assert ax.get_xaxis().get_label().get_text() == "direction [deg]"
    width, height = fig.get_size_inches()
    plt.close(fig)
    assert DPI >= 200
    with Image.open(out / "failure_rate.png") as png:
        assert png.size == (round(width * DPI), round(height * DPI))
    assert (out / "failure_rate.svg").read_text().lstrip().startswith("<?xml")
    assert (out / "failure_rate.pdf").read_bytes()[:5] == b"%PDF-"


def test_rates_along_a_single_seeded_axis_get_wilson_intervals():
    """One swept axis of a random disturbance: each value is one cell of seeded replicates,
    whose rate gets the Wilson interval (scipy's); a second swept axis pools, with none."""
    failed = [True, False, False, True, True, True]
    table = pa.table({"trajectory": ["p"] * 6, "setting": [0, 0, 0, 1, 1, 1],
                      "peak_max": [100.0] * 3 + [200.0] * 3, "failed": failed})
    rates = rates_along(table, "peak_max", {0: True, 1: True})["p"]
    assert rates["failure_rate"] == pytest.approx([1 / 3, 1.0])
    for (k, n), ci in zip([(1, 3), (3, 3)], rates["failure_rate_ci95"], strict=True):
        wilson = binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert ci == pytest.approx([wilson.low, wilson.high], abs=1e-12)
    pooled = table.append_column("direction", pa.array([0.0, 90.0, 0.0, 90.0, 0.0, 90.0]))
    pooled = pooled.set_column(1, "setting", pa.array([0, 1, 2, 3, 4, 5]))
    assert rates_along(pooled, "peak_max", None)["p"]["failure_rate_ci95"] == [None, None]
    # a table cut short by an interrupt may hold one setting per value of a two-axis sweep
    assert rates_along(table, "peak_max", None, other_axes=True)["p"]["failure_rate_ci95"] \
        == [None, None]
