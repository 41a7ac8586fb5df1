"""The embedded blueprint (runs side by side, a fixed camera, the opening time window) and the
status text of each run.

Laid out for a 1600×1000 window: per run a column of the 3-D view beside the status text, the
margins, and tabs holding the torques (shown first), the tracking errors and the saturation,
so that no row is squeezed below a readable height. Rerun draws a plot's legend inside the
plot, so every time axis runs :data:`LEGEND_BAND` of the run past its end and the legends sit
in that empty band's top corner; a plot of one series has none (its title names it). The time
panel is collapsed to its playback bar.

Rerun 0.41's blueprint has no field for the time cursor's position: the time panel's
archetype (``rerun.blueprint.archetypes.TimePanelBlueprint``) holds only state, timeline,
playback speed, fps, play state, loop mode and time selection, and the viewer reads no other
time-panel component. (A cursor can only be set from outside the file, on a running viewer:
``rerun.experimental.ViewerClient.set_time``.) So the recording opens *playing, looped over*
the window around the moment to review: the first saturation if a joint saturates, else the
largest |f|.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import rerun.blueprint as rrb

from rfp_sim.model.robot import Robot
from rfp_sim.prediction.run_report import run_report
from rfp_sim.recording.series import TIMELINE
from rfp_sim.sim.log import SimLog
from rfp_sim.sim.metrics import summarize

#: The opening window starts this long before the moment to review and ends after it [s].
WINDOW_BEFORE_S, WINDOW_AFTER_S = 0.1, 0.2
#: Playback speed of the opening loop (slow motion).
PLAYBACK_SPEED = 0.25
#: Camera distance from the middle of the base and EE paths, in units of their extent.
CAMERA_DISTANCE = 1.05
#: Direction from the target to the camera (unit vector, world frame).
CAMERA_DIRECTION = np.array([0.38, -0.85, 0.4]) / np.linalg.norm([0.38, -0.85, 0.4])
#: Share of the run's duration added to the right of every plot's time axis, left without data
#: for the legends (so no legend covers a curve).
LEGEND_BAND = 0.25
#: Heights of a run's rows: 3-D view and status, margins, the torque/error/saturation tabs.
ROW_SHARES = (9, 7, 7)


def focus_time(logs: Sequence[SimLog]) -> float | None:
    """First saturation over all runs, else the time of the largest |f| [s]; None if empty."""
    saturated = [log.t[np.argmax(log.saturated.any(axis=1))] for log in logs
                 if log.saturated.any()]
    if saturated:
        return float(min(saturated))
    peaks = [(float(np.max(f)), float(log.t[np.argmax(f)])) for log in logs if len(log.t)
             for f in [np.linalg.norm(log.f_ext, axis=1)]]
    return max(peaks)[1] if peaks else None


def camera(logs: Sequence[SimLog]) -> rrb.EyeControls3D:
    """Orbit camera on the EE paths and the base, from the arm's right (−y) and above, at
    :data:`CAMERA_DISTANCE` times their extent.

    The bundled scene's whiteboard stands across +x ahead of the base, and a push from behind
    points through it; :data:`CAMERA_DIRECTION` puts the eye just past the board's plane, so
    the board is seen almost edge-on and hides neither the arm in profile nor the force arrows
    and the admissible set at the EE."""
    points = np.vstack([np.zeros((1, 3)), *[log.ee_actual for log in logs if len(log.t)]])
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = 0.5 * (lo + hi)
    reach = max(float(np.linalg.norm(hi - lo)), 0.5)
    eye = target + CAMERA_DISTANCE * reach * CAMERA_DIRECTION
    return rrb.EyeControls3D(position=eye, look_target=target, eye_up=[0.0, 0.0, 1.0])


def _time_axis(t_start_s: float, t_end_s: float) -> rrb.TimeAxis:
    """The plots' shared time axis: the run's span plus :data:`LEGEND_BAND` of it on the right,
    empty of data, where the legends sit."""
    span = max(t_end_s - t_start_s, 1e-3)
    return rrb.TimeAxis(view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.absolute(seconds=t_start_s),
        end=rrb.TimeRangeBoundary.absolute(seconds=t_end_s + LEGEND_BAND * span)))


def _plot(origin: str, name: str, axis: rrb.TimeAxis, *, legend: bool = True,
          axis_y: rrb.ScalarAxis | None = None) -> rrb.TimeSeriesView:
    """A time plot; its legend (if any) in the data-free band at the top right."""
    return rrb.TimeSeriesView(
        origin=origin, name=name, axis_x=axis, axis_y=axis_y,
        plot_legend=rrb.PlotLegend(corner="RightTop", visible=legend))


def _column(name: str, eye: rrb.EyeControls3D, scale_mm_per_n: float,
            axis: rrb.TimeAxis) -> rrb.Vertical:
    """One run: 3-D view beside its status text, the margins, then the torques, tracking errors
    and saturation as tabs."""
    root = f"/{name}"
    return rrb.Vertical(
        rrb.Horizontal(
            rrb.Spatial3DView(origin=f"{root}/world", eye_controls=eye,
                              name=f"{name}: arm, f and the exact admissible set "
                                   f"({scale_mm_per_n:g} mm per N)"),
            rrb.TextDocumentView(origin=f"{root}/status", name=f"{name}: run"),
            column_shares=[3, 2]),
        _plot(f"{root}/margin", f"{name}: margins [N] — ball radius (worst direction) and "
                                f"along f (|f| above: f outside)", axis),
        rrb.Tabs(
            _plot(f"{root}/torque", f"{name}: τ_cmd / limit", axis,
                  axis_y=rrb.ScalarAxis(range=(-1.15, 1.15))),
            rrb.Horizontal(
                _plot(f"{root}/error/joint_rad", f"{name}: ‖q_ref − q‖ [rad]", axis,
                      legend=False),
                _plot(f"{root}/error/ee_mm", f"{name}: EE error [mm]", axis, legend=False),
                name=f"{name}: tracking errors"),
            _plot(f"{root}/saturation", f"{name}: saturated joints", axis, legend=False),
            active_tab=0, name=f"{name}: torques, errors, saturation"),
        row_shares=list(ROW_SHARES))


def blueprint(names: Sequence[str], logs: Sequence[SimLog] = (),
              scale_m_per_n: float = 2.5e-4, end_s: float | None = None) -> rrb.Blueprint:
    """Runs side by side; the time panel collapsed, looping over the window of
    :func:`focus_time`; the plots share one time axis (see :func:`_time_axis`) up to ``end_s``,
    the last sample of any series [s] (default: the logs' last step; a plan's node margins
    reach the plan's end even when its run stopped early)."""
    eye = camera(logs)
    focus = focus_time(logs)
    times = [log.t for log in logs if len(log.t)]
    start = min(float(t[0]) for t in times) if times else 0.0
    if end_s is None:
        end_s = max(float(t[-1]) for t in times) if times else 1.0
    axis = _time_axis(start, end_s)
    panel = rrb.TimePanel(timeline=TIMELINE, state="collapsed")
    if focus is not None:
        window = rrb.components.AbsoluteTimeRange(
            min=int(1e9 * max(0.0, focus - WINDOW_BEFORE_S)),
            max=int(1e9 * (focus + WINDOW_AFTER_S)))
        panel = rrb.TimePanel(timeline=TIMELINE, state="collapsed", time_selection=window,
                              loop_mode="selection", play_state="playing",
                              playback_speed=PLAYBACK_SPEED)
    columns = [_column(n, eye, 1e3 * scale_m_per_n, axis) for n in names]
    return rrb.Blueprint(rrb.Horizontal(*columns), panel, collapse_panels=True)


def status_text(name: str, description: str, log: SimLog,
                context: Mapping[str, object], robot: Robot | None = None) -> str:
    """Markdown, short enough for the text view beside the 3-D view: the run, the context
    (scenario, push, ...) on one line, what the simulation did (the verdict of
    :mod:`rfp_sim.prediction.run_report`, with ``robot``) and the prediction labelled as one,
    then the largest push and the margins."""
    s = summarize(log)
    lines = [f"**{name}**" + (f" — {description}" if description else ""), ""]
    if context:
        lines += [" · ".join(f"{key}: {value}" for key, value in context.items()), ""]
    if robot is not None:
        first, *rest = run_report(robot, log).lines()
        lines += [f"- **{first}**", *(f"- {line}" for line in rest)]
    else:
        if log.diverged:
            lines.append(f"- **diverged** after {log.steps_completed} of {log.steps_planned} "
                         f"steps: {log.divergence_reason}")
        else:
            lines.append(f"- completed {log.steps_completed} steps ({log.duration_s:g} s)")
        lines += [f"- outside the exact set {s.time_outside_exact_s:.3f} s",
                  f"- a joint saturated {s.saturated_pct:.1f} % of steps"]

    def num(value: float | None, fmt: str) -> str:
        return "n/a" if value is None else format(value, fmt)

    f_norm = np.linalg.norm(log.f_ext[:log.steps_completed], axis=1)
    if f_norm.size and f_norm.max() > 0.0:
        k = int(np.argmax(f_norm))
        lines.append(f"- largest push (light-red arrow) {f_norm[k]:.0f} N at "
                     f"t = {log.t[k]:.3f} s")
    lines += [
        f"- min margin exact {num(s.min_margin_exact_n, '.0f')} N, "
        f"pinv {num(s.min_margin_pinv_n, '.0f')} N",
        f"- max error {num(s.max_err_joint_rad, '.4f')} rad, "
        f"EE {num(None if s.max_err_ee_m is None else 1e3 * s.max_err_ee_m, '.1f')} mm",
    ]
    return "\n".join(lines)
