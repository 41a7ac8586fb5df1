"""The embedded blueprint (runs side by side, a fixed camera, the opening time window) and the
status text of each run.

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
    """Orbit camera on the EE paths and the base, from the front right, above."""
    points = np.vstack([np.zeros((1, 3)), *[log.ee_actual for log in logs if len(log.t)]])
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = 0.5 * (lo + hi)
    reach = max(float(np.linalg.norm(hi - lo)), 0.5)
    eye = target + 1.4 * reach * np.array([0.75, -0.55, 0.45])
    return rrb.EyeControls3D(position=eye, look_target=target, eye_up=[0.0, 0.0, 1.0])


def _column(name: str, eye: rrb.EyeControls3D, scale_mm_per_n: float) -> rrb.Vertical:
    root = f"/{name}"
    legend = rrb.PlotLegend(corner="LeftTop")
    return rrb.Vertical(
        rrb.Horizontal(
            rrb.Spatial3DView(origin=f"{root}/world", eye_controls=eye,
                              name=f"{name}: arm, force f, exact admissible set "
                                   f"({scale_mm_per_n:g} mm per N)"),
            rrb.TextDocumentView(origin=f"{root}/status", name=f"{name}: run"),
            column_shares=[2, 1]),
        rrb.TimeSeriesView(origin=f"{root}/margin", plot_legend=legend,
                           name=f"{name}: margins and |f| [N]"),
        rrb.TimeSeriesView(origin=f"{root}/torque", plot_legend=rrb.PlotLegend(corner="RightTop"),
                           axis_y=rrb.ScalarAxis(range=(-1.15, 1.15)),
                           name=f"{name}: τ_cmd / limit per joint"),
        rrb.Horizontal(
            rrb.TimeSeriesView(origin=f"{root}/error/joint_rad", name=f"{name}: joint error [rad]"),
            rrb.TimeSeriesView(origin=f"{root}/error/ee_mm", name=f"{name}: EE error [mm]"),
            rrb.TimeSeriesView(origin=f"{root}/saturation", name=f"{name}: saturated joints")),
        row_shares=[6, 4, 6, 2])


def blueprint(names: Sequence[str], logs: Sequence[SimLog] = (),
              scale_m_per_n: float = 2.5e-4) -> rrb.Blueprint:
    """Runs side by side; the time panel loops over the window of :func:`focus_time`."""
    eye = camera(logs)
    focus = focus_time(logs)
    panel = rrb.TimePanel(timeline=TIMELINE)
    if focus is not None:
        window = rrb.components.AbsoluteTimeRange(
            min=int(1e9 * max(0.0, focus - WINDOW_BEFORE_S)),
            max=int(1e9 * (focus + WINDOW_AFTER_S)))
        panel = rrb.TimePanel(timeline=TIMELINE, time_selection=window, loop_mode="selection",
                              play_state="playing", playback_speed=PLAYBACK_SPEED)
    columns = [_column(n, eye, 1e3 * scale_m_per_n) for n in names]
    return rrb.Blueprint(rrb.Horizontal(*columns), panel, collapse_panels=True)


def status_text(name: str, description: str, log: SimLog,
                context: Mapping[str, object], robot: Robot | None = None) -> str:
    """Markdown: what the run is, the scenario and push, what the simulation did (the verdict,
    :mod:`rfp_sim.prediction.run_report`, with ``robot``), the prediction labelled as one, and its
    summary numbers."""
    s = summarize(log)
    lines = [f"### {name}" + (f" — {description}" if description else "")]
    lines += [f"- {key}: {value}" for key, value in context.items()]
    if robot is not None:
        first, *rest = run_report(robot, log).lines()
        lines += [f"- **{first}**", *(f"- {line}" for line in rest)]
    elif log.diverged:
        lines.append(f"- **diverged** after {log.steps_completed} of {log.steps_planned} "
                     f"steps: {log.divergence_reason}")
    else:
        lines.append(f"- completed {log.steps_completed} steps ({log.duration_s:g} s)")

    def num(value: float | None, fmt: str) -> str:
        return "n/a" if value is None else format(value, fmt)

    lines += [
        f"- max \\|f\\| {num(s.max_f_ext_n, '.0f')} N, outside the exact set "
        f"{s.time_outside_exact_s:.3f} s, a joint saturated {s.saturated_any_pct:.1f} % of steps",
        f"- min margin exact {num(s.min_margin_exact_n, '.0f')} N, "
        f"pinv {num(s.min_margin_pinv_n, '.0f')} N",
        f"- max error {num(s.max_err_joint_rad, '.4f')} rad, "
        f"EE {num(None if s.max_err_ee_m is None else 1e3 * s.max_err_ee_m, '.1f')} mm",
        "",
        "margin = largest-ball radius (worst direction); directional margin = the largest "
        "force along the current f that stays admissible: |f| above the directional exact "
        "curve means f is outside.",
    ]
    return "\n".join(lines)
