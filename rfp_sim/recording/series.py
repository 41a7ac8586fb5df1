"""Time series of one run (every simulation step): margins, directional margins, |f|, tracking
errors, normalised torques and saturation, each with its fixed style (:mod:`.style`)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

import numpy as np
import rerun as rr
from rerun import ComponentColumn

from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import node_margins
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.recording.style import (
    DIRECTIONAL_EXACT,
    DIRECTIONAL_PINV,
    ERR_EE,
    ERR_JOINT,
    FORCE_NORM,
    LIMIT,
    MARGIN_EXACT,
    MARGIN_PINV,
    PLANNED_EXACT,
    PLANNED_PINV,
    SATURATED,
    SeriesStyle,
    joint_colors,
)
from rfp_sim.sim.log import SimLog

TIMELINE = "sim_time"


class Sink(Protocol):
    """What the loggers call: a ``rerun.RecordingStream`` or the writer's static-first front."""

    def log(self, path: str, entity: rr.AsComponents, *, static: bool = False) -> None: ...

    def set_time(self, timeline: str, *, duration: float) -> None: ...

    def send_columns(self, path: str, *, indexes: list[rr.TimeColumn],
                     columns: Iterable[ComponentColumn]) -> None: ...
#: Spacing of the dots that draw the torque limits, alternately at +1 and −1 [s].
LIMIT_DOT_S = 0.01


def time_column(t: np.ndarray) -> list[rr.TimeColumn]:
    """The ``sim_time`` index [s] of a column batch."""
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float))]


def send_scalars(stream: Sink, path: str, index: list[rr.TimeColumn],
                 values: np.ndarray) -> None:
    """A (K,) or (K, S) series in one ``send_columns`` call at ``index`` (:func:`time_column`
    of K times, shared by the series of one run)."""
    values = np.asarray(values, dtype=float)
    cols = rr.Scalars.columns(scalars=values)
    if values.ndim == 2:
        cols = cols.partition([values.shape[1]] * values.shape[0])
    stream.send_columns(path, indexes=index, columns=cols)


def _line(stream: Sink, path: str, style: SeriesStyle) -> None:
    stream.log(path, rr.SeriesLines(names=style.name, colors=[style.color],
                                    widths=style.width), static=True)


def _points(stream: Sink, path: str, style: SeriesStyle, size: float) -> None:
    stream.log(path, rr.SeriesPoints(names=style.name, colors=[style.color],
                                     marker_sizes=size), static=True)


def _gapped(stream: Sink, path: str, t: np.ndarray, values: np.ndarray) -> None:
    """A series that is undefined (NaN) at some steps: the defined steps, and a ``Clear`` at the
    first step of each gap so the line is broken there. ``-inf`` (no admissible force along
    the direction at all: τ_req beyond its limits) is drawn as 0."""
    defined = ~np.isnan(values)
    if not np.any(defined):
        return
    send_scalars(stream, path, time_column(t[defined]), np.maximum(values[defined], 0.0))
    for k in np.flatnonzero(defined[:-1] & ~defined[1:]) + 1:
        stream.set_time(TIMELINE, duration=float(t[k]))
        stream.log(path, rr.Clear(recursive=False))


def log_series(stream: Sink, root: str, robot: Robot, log: SimLog,
               traj: Trajectory | None) -> None:
    """All per-step series of one run under ``root``."""
    t = log.t
    index = time_column(t)
    for leaf, style, values in (("margin_exact", MARGIN_EXACT, log.margin_exact_n),
                                ("margin_pinv", MARGIN_PINV, log.margin_pinv_n),
                                ("f_norm", FORCE_NORM, np.linalg.norm(log.f_ext, axis=1))):
        _line(stream, f"{root}/margin/{leaf}", style)
        send_scalars(stream, f"{root}/margin/{leaf}", index, values)
    for leaf, style, values in (("directional_exact", DIRECTIONAL_EXACT,
                                 log.directional_margin_exact_n),
                                ("directional_pinv", DIRECTIONAL_PINV,
                                 log.directional_margin_pinv_n)):
        _line(stream, f"{root}/margin/{leaf}", style)
        _gapped(stream, f"{root}/margin/{leaf}", t, values)
    if traj is not None:
        for method, style in (("exact", PLANNED_EXACT), ("pinv", PLANNED_PINV)):
            planned = node_margins(traj, robot, method)  # all M nodes, g(q_M) at the last
            path = f"{root}/margin/planned_{method}"
            _points(stream, path, style, style.width)
            send_scalars(stream, path, time_column(traj.t - traj.t[0]),
                         np.asarray(planned.radius_n))
    _line(stream, f"{root}/error/joint_rad", ERR_JOINT)
    send_scalars(stream, f"{root}/error/joint_rad", index, log.err_joint_rad)
    _line(stream, f"{root}/error/ee_mm", ERR_EE)
    send_scalars(stream, f"{root}/error/ee_mm", index, 1e3 * log.err_ee_m)
    _log_torques(stream, root, robot, log, index)
    _line(stream, f"{root}/saturation/joints", SATURATED)
    send_scalars(stream, f"{root}/saturation/joints", index, log.saturated.sum(axis=1))


def _log_torques(stream: Sink, root: str, robot: Robot, log: SimLog,
                 index: list[rr.TimeColumn]) -> None:
    """τ_cmd normalised to [−1, 1] by the limits, one hue per joint; the limits as grey dots
    (one series)."""
    lim = robot.limits
    mid, half = 0.5 * (lim.tau_max + lim.tau_min), 0.5 * (lim.tau_max - lim.tau_min)
    names = list(robot.joint_names)
    stream.log(f"{root}/torque/cmd", rr.SeriesLines(names=names,
               colors=joint_colors(len(names))), static=True)
    if not len(log.t):
        return
    send_scalars(stream, f"{root}/torque/cmd", index, (log.tau_cmd - mid) / half)
    # one point series for both limits (one legend entry): +1 and −1 in turn, LIMIT_DOT_S apart
    dots = np.arange(log.t[0], log.t[-1] + 1e-12, LIMIT_DOT_S)
    stream.log(f"{root}/torque/limit", rr.SeriesPoints(
        names=LIMIT.name, colors=[LIMIT.color], marker_sizes=LIMIT.width), static=True)
    send_scalars(stream, f"{root}/torque/limit", time_column(dots),
                 np.where(np.arange(len(dots)) % 2 == 0, 1.0, -1.0))
