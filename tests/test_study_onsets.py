"""A study's onset columns and the polar figure drawn from them.

A held pose (no planning) under the paper's impulse swept over two directions and two peaks,
with the measured onset asked for. The columns and the figure's arrays are checked against
values computed here: the static prediction and the bisection in MuJoCo called directly for
the same plant, controller and push, and the smallest failing peak from the rows.
"""

from __future__ import annotations

import json

import matplotlib.pyplot as plt
import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers.trajectories import Q_START, hold
from PIL import Image

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.directions import force_direction_from_angle
from rfp_sim.prediction import ImpulsePush, OnsetPredictor, saturation_onset
from rfp_sim.study import run_study
from rfp_sim.study.plots import DPI, polar_figure
from rfp_sim.study.run_study import make_spec
from rfp_sim.study.sweep_onsets import sweep_onsets

ANGLES = (0.0, 90.0)
PEAKS = (150.0, 400.0)


@pytest.fixture(scope="module")
def study(lwr, tmp_path_factory):
    folder = tmp_path_factory.mktemp("onsets")
    plan = hold(lwr, Q_START, 1.0).save(folder / "held.npz")
    args = {"trajectories": [str(plan)], "disturbance": "impulse",
            "sweep": {"direction": ANGLES, "peak": PEAKS}, "measure_onset": True}
    table = run_study(out=folder / "out", **args)
    return folder / "out", table, make_spec(**args)


def test_rows_carry_the_prediction_and_the_measured_onset(lwr, study):
    """Each row's predicted and measured onset are the static prediction and the bisection of
    its push, called here for the same plant and controller; the same for every peak."""
    _, table, _ = study
    rows = table.to_pylist()
    controller = default_controller(lwr)
    traj = hold(lwr, Q_START, 1.0)
    predictor = OnsetPredictor(lwr, traj, controller, 0.5, push=ImpulsePush(0.02))
    for angle in ANGLES:
        u = force_direction_from_angle(angle)
        static = predictor.predict(u, "static")
        measured = saturation_onset(lwr, traj, controller, u, 0.5, push=ImpulsePush(0.02))
        mine = [r for r in rows if r["direction"] == angle]
        assert len(mine) == len(PEAKS)
        for r in mine:
            assert r["predicted_onset_n"] == pytest.approx(static.onset_n, rel=1e-12)
            assert r["predicted_onset_flags"] == ",".join(static.validity.flags)
            assert r["predicted_onset_reason"] == static.validity.reason
            assert r["measured_onset_n"] == pytest.approx(measured.onset_n, rel=1e-12)


def test_polar_figure_draws_the_onsets_and_failures_of_the_rows(study):
    """summary.json's per-direction arrays and the figure's lines (read back by their gid)
    are the rows' predicted and measured onsets and the smallest failing peak per direction;
    the PNG is at DPI beside an SVG and a PDF."""
    out, table, spec = study
    rows = pq.read_table(out / "episodes.parquet").to_pylist()
    summary = json.loads((out / "summary.json").read_text())["sweep_onsets"]["held"]
    assert summary["direction_deg"] == list(ANGLES)
    for k, angle in enumerate(ANGLES):
        mine = [r for r in rows if r["direction"] == angle]
        failing = [r["peak"] for r in mine if r["failed"]]
        assert summary["predicted_onset_n"][k] == mine[0]["predicted_onset_n"]
        assert summary["measured_onset_n"][k] == mine[0]["measured_onset_n"]
        assert summary["failure_peak_n"][k] == (min(failing) if failing else None)
    onsets = sweep_onsets(spec, table)["held"]
    fig = polar_figure({"held": onsets})
    lines = {line.get_gid(): line for ax in fig.axes for line in ax.lines if line.get_gid()}
    theta = np.deg2rad(np.array(ANGLES))
    measured = lines["held/measured"].get_data()
    np.testing.assert_allclose(measured[0], theta)
    np.testing.assert_allclose(measured[1], summary["measured_onset_n"])
    drawn = {}
    for kind in ("predicted", "flagged"):
        for t, r in zip(*lines[f"held/{kind}"].get_data(), strict=True):
            drawn[round(float(np.rad2deg(t)), 9)] = (r, kind == "flagged")
    assert drawn == {a: (summary["predicted_onset_n"][k], summary["predicted_flagged"][k])
                     for k, a in enumerate(ANGLES)}
    failure = lines["held/failure"].get_data()[1]
    np.testing.assert_array_equal(failure, np.array(summary["failure_peak_n"], dtype=float))
    width, height = fig.get_size_inches()
    plt.close(fig)
    half = onsets._replace(**{f: getattr(onsets, f) / 2 for f in (
        "predicted_n", "measured_n", "failure_n", "held_n", "dense_predicted_n")},
        top_peak_n=onsets.top_peak_n / 2)
    pair = polar_figure({"held": onsets, "half": half})  # one radial scale for both
    assert [ax.get_ylim() for ax in pair.axes if ax.name == "polar"] == \
        [fig.axes[0].get_ylim()] * 2
    plt.close(pair)
    with Image.open(out / "sweep_polar.png") as png:
        assert png.size == (round(width * DPI), round(height * DPI))
    assert (out / "sweep_polar.svg").read_text().lstrip().startswith("<?xml")
    assert (out / "sweep_polar.pdf").read_bytes()[:5] == b"%PDF-"
