"""A written .rrd read back with rerun.chunk.RrdReader: the series equal independent
computations (LPs over the admissible set, qhull volumes), the mesh has normals and edges,
styles are fixed, the blueprint opens on the push with the run's text and leaves its plots a
band without data for their legends; and what the viewer checks expect of a file (its time
range, rows and plot colours), their image test and their procedure against a scripted viewer."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pyarrow as pa
import pytest
import rerun.blueprint as rrb
from helpers.trajectories import min_jerk
from rerun.chunk import RrdReader
from scipy.spatial import ConvexHull
from test_polytope_directional import lp_exit

from rfp_sim.controllers import ComputedTorque, design_gains
from rfp_sim.disturbance.profiles import Impulse, Step
from rfp_sim.errors import RfpSimError
from rfp_sim.plan.margins import node_torques
from rfp_sim.polytope import largest_ball_lp, residual_force_polytope
from rfp_sim.recording import RecordingOptions, RunRecord, write_recording
from rfp_sim.recording.expected import (
    MIN_CURVE_SHARE,
    curve_share,
    missing_rows,
    read_content,
)
from rfp_sim.recording.layout import LEGEND_BAND
from rfp_sim.recording.series import LIMIT_DOT_S
from rfp_sim.recording.style import FORCE_NORM, MARGIN_EXACT, joint_colors
from rfp_sim.recording.viewer_check import Snapshot, ViewInfo, check
from rfp_sim.sim import simulate


def _table(chunk) -> dict:
    batch = chunk.to_record_batch()
    return {name: (batch.column(name).cast(pa.int64()).to_pylist() if name == "sim_time"
                   else batch.column(name).to_pylist())
            for name in batch.schema.names if name not in ("log_time", "log_tick")}


def _read(path, store=None) -> tuple[dict, dict]:
    """Per entity: {column name: list of values} in time order (None where a row lacks the
    column, e.g. a Clear); and the static columns."""
    rows: dict = defaultdict(list)
    static: dict = defaultdict(dict)
    for chunk in RrdReader(str(path)).stream(store=store):
        table = _table(chunk)
        if chunk.is_static:
            static[chunk.entity_path].update(table)
            continue
        count = len(next(iter(table.values())))
        rows[chunk.entity_path] += [{k: v[i] for k, v in table.items()} for i in range(count)]
    timed: dict = {}
    for entity, entries in rows.items():
        entries.sort(key=lambda row: row.get("sim_time", 0))
        names = dict.fromkeys(k for row in entries for k in row)
        timed[entity] = {k: [row.get(k) for row in entries] for k in names}
    return timed, static


def _series(timed: dict, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and values of a scalar entity (Clear rows dropped)."""
    cols = timed[entity]
    rows = [(t, v[0]) for t, v in zip(cols["sim_time"], cols["Scalars:scalars"], strict=True)
            if v]
    return 1e-9 * np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


@pytest.fixture(scope="module")
def runs(lwr):
    robot = lwr
    traj = min_jerk(robot)
    ctrl = ComputedTorque(robot, design_gains(50.0, 1.0, robot.nq, integral=True))
    ok = simulate(robot, traj, ctrl, Impulse(0.0, 120.0))
    window = simulate(robot, traj, ctrl, Step([0.3, -1.0, 0.2], 80.0, onset_s=0.2, end_s=0.6))
    bad = simulate(robot, traj, ctrl, Step([0, 0, 1.0], 1e14, onset_s=0.3))  # MuJoCo rejects it
    return robot, traj, ok, window, bad


@pytest.fixture(scope="module")
def recorded(runs, tmp_path_factory):
    robot, traj, ok, window, _ = runs
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    write_recording(path, robot, [RunRecord("run", ok, traj, "test motion"),
                                  RunRecord("win", window, traj)],
                    context={"scenario": "unit test", "push": "120 N impulse"})
    return path, _read(path)


def test_series_equal_the_arrays(runs, recorded):
    robot, traj, log, _, _ = runs
    path, (timed, static) = recorded
    assert [p.name for p in path.parent.iterdir()] == ["run.rrd"]  # no temporary left behind
    for entity, array in (("margin/margin_exact", log.margin_exact_n),
                          ("margin/margin_pinv", log.margin_pinv_n),
                          ("margin/f_norm", np.linalg.norm(log.f_ext, axis=1)),
                          ("error/joint_rad", log.err_joint_rad),
                          ("error/ee_mm", 1e3 * log.err_ee_m)):
        times, values = _series(timed, f"/run/{entity}")
        np.testing.assert_allclose(values, array, rtol=1e-12)
        np.testing.assert_allclose(times, log.t, atol=1e-9)
    torque = np.array(timed["/run/torque/cmd"]["Scalars:scalars"])
    np.testing.assert_allclose(torque, log.tau_cmd / robot.limits.tau_max, atol=1e-12)
    planned = np.array(timed["/run/margin/planned_exact"]["Scalars:scalars"])[:, 0]
    lim = robot.limits  # the node margins: an LP at each node torque (g(q_M) at the last)
    lp = [largest_ball_lp(robot.ee_jacobian(q), tau, lim.tau_min, lim.tau_max).radius_n
          for q, tau in zip(traj.q, node_torques(traj, robot), strict=True)]
    np.testing.assert_allclose(planned, lp, rtol=1e-9)
    # 3-D at the default 100 Hz: one transform per body and frame, arrows, admissible sets
    assert len(timed["/run/world/robot/kuka_lwr4_link4"]["Transform3D:translation"]) == 100
    arrows = np.array([v[0] for v in timed["/run/world/force"]["Arrows3D:vectors"]])
    np.testing.assert_allclose(arrows, 2.5e-4 * log.f_ext[::10], rtol=1e-6, atol=1e-9)
    assert len(timed["/run/world/admissible_set_exact"]["Mesh3D:vertex_positions"]) == 100
    assert any(p.startswith("/run/world/robot/world_body") for p in static)  # the whiteboard


def test_directional_margin_is_the_lp_exit_along_f(runs, recorded):
    """Independent HiGHS LPs (max s with s·f/|f| admissible) at sampled steps, on Pinocchio's
    Jacobian; and |f| above the exact directional margin exactly where f is not admissible."""
    robot, _, log, window, _ = runs
    _, (timed, _) = recorded
    assert not window.diverged
    lim = robot.limits
    for method in ("exact", "pinv"):
        times, values = _series(timed, f"/run/margin/directional_{method}")
        np.testing.assert_allclose(times, log.t, atol=1e-9)  # the impulse is never exactly 0
        for k in (0, 250, 480, 500, 520, 999):
            f = log.f_ext[k]
            expected = lp_exit(robot.ee_jacobian(log.q[k]), log.tau_required[k], lim.tau_min,
                               lim.tau_max, f / np.linalg.norm(f), method)
            assert values[k] == pytest.approx(expected, rel=1e-7)
    _, exact = _series(timed, "/run/margin/directional_exact")
    outside = np.linalg.norm(log.f_ext, axis=1) > exact
    np.testing.assert_array_equal(outside, ~log.inside_exact)
    # a push window: the series exists only where f != 0 and is cleared (a gap) after it
    times, _ = _series(timed, "/win/margin/directional_exact")
    pushed = np.any(window.f_ext != 0.0, axis=1)
    np.testing.assert_allclose(times, window.t[pushed], atol=1e-9)
    clears = [t for t, v in zip(timed["/win/margin/directional_exact"]["sim_time"],
                                timed["/win/margin/directional_exact"]["Scalars:scalars"],
                                strict=True) if not v]
    assert clears == [round(1e9 * window.t[np.flatnonzero(pushed)[-1] + 1])]


def test_admissible_set_mesh_has_normals_edges_and_the_qhull_volume(runs, recorded):
    robot, _, log, _, _ = runs
    _, (timed, _) = recorded
    mesh = timed["/run/world/admissible_set_exact"]
    edges = timed["/run/world/admissible_set_exact/edges"]["LineStrips3D:strips"]
    assert len(edges) == len(mesh["Mesh3D:vertex_positions"])
    lim = robot.limits
    for frame in (0, 50, 99):
        k = 10 * frame
        verts = np.array(mesh["Mesh3D:vertex_positions"][frame])
        normals = np.array(mesh["Mesh3D:vertex_normals"][frame])
        tris = np.array(mesh["Mesh3D:triangle_indices"][frame])
        assert normals.shape == verts.shape
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=1e-6)
        f = (verts - log.ee_actual[k]) / 2.5e-4  # back to force space [N]
        a, b, c = f[tris[:, 0]], f[tris[:, 1]], f[tris[:, 2]]
        cross = np.cross(b - a, c - a)
        facing = np.einsum("ij,ij->i", cross, normals[tris[:, 0]])
        assert np.all(facing >= -1e-6 * np.linalg.norm(cross, axis=1))  # normals point out
        volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
        hull = residual_force_polytope(robot.ee_jacobian(log.q[k]), log.tau_required[k],
                                       lim.tau_min, lim.tau_max).vertices()
        assert volume == pytest.approx(ConvexHull(hull).volume, rel=1e-5)
        segments = np.array(edges[frame])  # (E, 2, 3), ends are mesh corners
        assert segments.shape[1:] == (2, 3) and len(segments) >= 12
        gap = np.linalg.norm(segments.reshape(-1, 1, 3) - verts[None], axis=2).min(axis=1)
        assert gap.max() < 1e-6


def test_styles_are_fixed_across_runs_and_files(runs, recorded, tmp_path):
    robot, _, _, _, bad = runs
    _, (_, static) = recorded
    other = write_recording(tmp_path / "other.rrd", robot, [RunRecord("x", bad, None)])
    _, static_other = _read(other)
    leaves = ("margin/margin_exact", "margin/margin_pinv", "margin/directional_exact",
              "margin/directional_pinv", "margin/f_norm", "error/joint_rad", "error/ee_mm",
              "torque/cmd", "saturation/joints")
    for leaf in leaves:
        colours = static[f"/run/{leaf}"]["SeriesLines:colors"]
        assert colours == static[f"/win/{leaf}"]["SeriesLines:colors"]
        assert colours == static_other[f"/x/{leaf}"]["SeriesLines:colors"]
    in_margin_plot = [static[f"/run/margin/{leaf}"]["SeriesLines:colors"][0][0] for leaf in
                      ("margin_exact", "margin_pinv", "directional_exact", "directional_pinv",
                       "f_norm")]
    assert len(set(in_margin_plot)) == len(in_margin_plot)
    joints = static["/run/torque/cmd"]["SeriesLines:colors"][0]
    assert len(set(joints)) == robot.nq  # one hue per joint
    limits = static["/run/torque/limit"]["SeriesPoints:colors"][0]
    assert not set(limits) & set(joints)  # the limits look different from every joint


def test_blueprint_opens_on_the_push_with_a_text_view(runs, recorded):
    _, _, log, _, _ = runs
    path, (_, static) = recorded
    reader = RrdReader(str(path))
    timed_bp, static_bp = _read(path, store=reader.blueprints()[0])
    panel = {**static_bp["/time_panel"], **{k: v[-1] for k, v in timed_bp["/time_panel"].items()}}
    selection = panel["TimePanelBlueprint:time_selection"][0]
    peak = round(1e9 * log.t[np.argmax(np.linalg.norm(log.f_ext, axis=1))])
    assert selection["min"] <= peak <= selection["max"] and selection["max"] < log.t[-1] * 1e9
    assert panel["TimePanelBlueprint:loop_mode"] and panel["TimePanelBlueprint:timeline"]
    views = {cols["ViewBlueprint:space_origin"][-1][0]: cols["ViewBlueprint:class_identifier"]
             [-1][0] for entity, cols in timed_bp.items() if "ViewBlueprint:space_origin" in cols}
    assert views["/run/status"] == "TextDocument"
    assert views["/run/world"] == "3D"
    assert any("EyeControls3D:position" in cols for cols in timed_bp.values())
    text = static["/run/status"]["TextDocument:text"][0][0]
    assert "test motion" in text and "unit test" in text and "120 N impulse" in text
    assert f"{np.max(np.linalg.norm(log.f_ext, axis=1)):.0f} N" in text


def test_diverged_run_gives_a_marked_partial_recording(runs, tmp_path):
    robot, traj, ok, _, bad = runs
    assert bad.diverged
    path = write_recording(tmp_path / "two.rrd", robot,
                           [RunRecord("ok", ok, traj), RunRecord("bad", bad, traj)],
                           options=RecordingOptions(record_hz=50.0))
    timed, static = _read(path)
    assert len(timed["/bad/margin/margin_exact"]["Scalars:scalars"]) == bad.steps_completed
    assert len(timed["/ok/margin/margin_exact"]["Scalars:scalars"]) == 1000
    assert len(timed["/ok/world/force"]["Arrows3D:vectors"]) == 50
    text = static["/bad/status"]["TextDocument:text"][0][0]
    assert "verdict: diverged" in text and str(bad.steps_completed) in text
    ok_text = static["/ok/status"]["TextDocument:text"][0][0]
    assert "verdict: " in ok_text and "prediction (static" in ok_text
    with pytest.raises(RfpSimError, match="record_hz"):
        RecordingOptions(record_hz=0.0)


def test_torque_limits_are_one_series_of_dots_at_plus_and_minus_one(runs, recorded):
    _, _, log, _, _ = runs
    _, (timed, static) = recorded
    times, values = _series(timed, "/run/torque/limit")
    np.testing.assert_allclose(times, np.arange(log.t[0], log.t[-1] + 1e-12, LIMIT_DOT_S),
                               atol=1e-9)
    np.testing.assert_array_equal(values, np.resize([1.0, -1.0], len(values)))
    assert len(static["/run/torque/limit"]["SeriesPoints:names"][0]) == 1  # one legend entry


def test_largest_push_is_drawn_from_the_first_frame(runs, recorded):
    """A static arrow at the EE where |f| peaks, along that f at the recording's force scale."""
    _, _, log, _, _ = runs
    _, (_, static) = recorded
    k = int(np.argmax(np.linalg.norm(log.f_ext, axis=1)))
    arrow = static["/run/world/largest_push"]
    np.testing.assert_allclose(arrow["Arrows3D:vectors"][0][0], 2.5e-4 * log.f_ext[k],
                               rtol=1e-6)
    np.testing.assert_allclose(arrow["Arrows3D:origins"][0][0], log.ee_actual[k], rtol=1e-6)


def _blueprint_entities(path) -> dict:
    """Blueprint entity -> {component: last value}."""
    timed_bp, static_bp = _read(path, store=RrdReader(str(path)).blueprints()[0])
    out: dict = defaultdict(dict)
    for entity, cols in static_bp.items():
        out[entity].update({k: v[-1] for k, v in cols.items()})
    for entity, cols in timed_bp.items():
        out[entity].update({k: v[-1] for k, v in cols.items() if k != "sim_time"})
    return out


def test_plots_leave_a_band_without_data_for_their_legends(runs, recorded):
    """Every plot's time axis runs LEGEND_BAND of the recording's span past its last sample;
    legends sit in that band's top corner and only where a plot has several series; the time
    panel is collapsed and the torques, errors and saturation are tabs on the torques."""
    _, traj, log, window, _ = runs
    path, (_, static) = recorded
    bp = _blueprint_entities(path)
    t_end = max(log.t[-1], window.t[-1], traj.t[-1] - traj.t[0])  # the last sample [s]
    series = {entity: len(cols.get("SeriesLines:names", cols.get("SeriesPoints:names"))[0])
              for entity, cols in static.items()
              if "SeriesLines:names" in cols or "SeriesPoints:names" in cols}
    origins = {entity: cols["ViewBlueprint:space_origin"][0] for entity, cols in bp.items()
               if cols.get("ViewBlueprint:class_identifier") == ["TimeSeries"]}
    assert len(origins) == 10  # five plots per run
    for view, origin in origins.items():
        span = bp[f"{view}/TimeAxis"]["TimeAxis:view_range"][0]
        assert span["start"] == round(1e9 * log.t[0])
        band = (span["end"] - 1e9 * t_end) / (1e9 * (t_end - log.t[0]))
        assert band == pytest.approx(LEGEND_BAND, rel=1e-3)  # ns rounding of the end
        n_series = sum(n for entity, n in series.items() if entity.startswith(origin + "/"))
        legend = bp[f"{view}/PlotLegend"]
        assert legend["PlotLegend:visible"] == [n_series > 1], origin
        assert legend["PlotLegend:corner"] == [rrb.components.Corner2D.RightTop.value]
    panel = bp["/time_panel"]
    assert panel["TimePanelBlueprint:state"] == [rrb.components.PanelState.Collapsed.value]
    tabs = [cols for cols in bp.values() if cols.get("ContainerBlueprint:container_kind")
            == [rrb.components.ContainerKind.Tabs.value]]
    assert len(tabs) == 2
    for tab in tabs:
        first = tab["ContainerBlueprint:contents"][0]
        assert tab["ContainerBlueprint:active_tab"] == [first]
        assert origins[f"/{first}"].endswith("/torque")


def test_read_content_gives_the_range_rows_opening_and_plot_colours(runs, recorded):
    _, traj, log, window, _ = runs
    path, _ = recorded
    content = read_content(path)
    assert content.timeline == "sim_time"
    t_end = max(log.t[-1], window.t[-1], traj.t[-1] - traj.t[0])
    assert content.time_range_ns == (round(1e9 * log.t[0]), round(1e9 * t_end))
    assert content.timed_rows["/run/margin/margin_exact"] == len(log.t)
    assert content.timed_rows["/win/world/force"] == 100  # 1 s at the default 100 Hz
    # opens on the largest push over both runs (neither saturates)
    assert not log.saturated.any() and not window.saturated.any()
    peaks = [(np.linalg.norm(lg.f_ext, axis=1).max(),
              lg.t[np.argmax(np.linalg.norm(lg.f_ext, axis=1))]) for lg in (log, window)]
    assert abs(content.opening_ns - 1e9 * max(peaks)[1]) <= 1  # ns rounding
    plots = {p.origin: p for p in content.plots}
    assert set(plots) == {f"/{run}/{leaf}" for run in ("run", "win") for leaf in
                          ("margin", "torque", "error/joint_rad", "error/ee_mm", "saturation")}
    assert {MARGIN_EXACT.color, FORCE_NORM.color} <= set(plots["/run/margin"].colours)
    assert set(map(tuple, joint_colors(7).tolist())) <= set(plots["/win/torque"].chromatic())
    assert all(p.chromatic() for p in plots.values())  # every plot has a non-grey series
    # on screen at opening: the margins and the active tab (torques), not the tabs behind it
    assert {o for o, p in plots.items() if p.shown} == {f"/{run}/{leaf}" for run in ("run", "win")
                                                       for leaf in ("margin", "torque")}
    held = dict(content.timed_rows, **{"/run/margin/f_norm": 10})
    del held["/win/torque/cmd"]
    assert missing_rows(content, held) == {
        "/run/margin/f_norm": (10, len(log.t)),
        "/win/torque/cmd": (0, content.timed_rows["/win/torque/cmd"])}


def _plot_png(curve: tuple[int, int, int] | None, swatches=((214, 39, 40), (31, 119, 180)),
              size=(600, 200)) -> bytes:
    """A dark plot with a grey grid and tick labels, a legend with colour swatches at the top
    right, and (optionally) a curve in ``curve`` over the left 80 % of the width."""
    import io

    from PIL import Image, ImageDraw

    w, h = size
    image = Image.new("RGB", size, (18, 20, 22))
    draw = ImageDraw.Draw(image)
    for x in range(0, w, 50):
        draw.line([(x, 0), (x, h)], fill=(60, 62, 64))
        draw.text((x + 2, h - 12), "+100 ms", fill=(125, 135, 140))
    for i, colour in enumerate(swatches):
        draw.ellipse([w - 90, 10 + 18 * i, w - 82, 18 + 18 * i], fill=colour)
        draw.text((w - 76, 8 + 18 * i), "label", fill=(200, 200, 200))
    if curve is not None:
        xs = np.arange(0, int(0.8 * w))
        ys = h / 2 + 0.35 * h * np.sin(xs / 40.0)
        draw.line(list(zip(xs.tolist(), ys.tolist(), strict=True)), fill=curve, width=2)
    out = io.BytesIO()
    image.save(out, format="PNG")
    return out.getvalue()


def test_curve_share_tells_a_drawn_plot_from_an_empty_one():
    colours = [(214, 39, 40), (31, 119, 180)]
    drawn = curve_share(_plot_png((214, 39, 40)), colours)
    empty = curve_share(_plot_png(None), colours)
    assert empty < 0.03  # the legend's swatches
    assert drawn == pytest.approx(0.8 + empty, abs=0.005)  # and the curve's columns
    assert empty < MIN_CURVE_SHARE < drawn
    assert curve_share(_plot_png((214, 39, 40)), []) == 0.0


class _ScriptedViewer:
    """A viewer that loads in steps (one per snapshot) and draws its plots or not."""

    def __init__(self, content, steps: list, *, drawn: bool = True, rows=None,
                 hidden: tuple[str, ...] = ()) -> None:
        self.content, self.steps, self.drawn, self.rows = content, list(steps), drawn, rows
        self.views = tuple(ViewInfo(f"id{i}", "TimeSeries", p.origin, True)
                           for i, p in enumerate(content.plots))
        self.hidden = {v.view_id for v in self.views if v.origin in hidden}
        self.times: list = []

    def snapshot(self):
        step = self.steps.pop(0) if len(self.steps) > 1 else self.steps[0]
        if step is None:
            return None
        loading, span = step
        return Snapshot(loading, {} if span == "absent" else {"sim_time": span}, self.views)

    def held_rows(self):
        return self.content.timed_rows if self.rows is None else self.rows

    def set_time(self, timeline, time_ns):
        self.times.append((timeline, time_ns))

    def screenshot(self, view_id=None):
        if view_id in self.hidden:
            return None
        if view_id is None:
            return b"whole window"
        plot = next(p for p, v in zip(self.content.plots, self.views, strict=True)
                    if v.view_id == view_id)
        return _plot_png(plot.chromatic()[0] if self.drawn else None)


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.now += s


def _run_check(viewer, content, timeout_s=60.0):
    clock = _Clock()
    return check(viewer, content, timeout_s=timeout_s, clock=clock, sleep=clock.sleep)


def test_check_passes_a_viewer_that_loads_and_draws(recorded):
    path, _ = recorded
    content = read_content(path)
    steps = [None, (("Waiting for data",), "absent"), ((), None), ((), content.time_range_ns)]
    viewer = _ScriptedViewer(content, steps, hidden=("/run/margin",))
    verdict = _run_check(viewer, content)
    assert verdict.ok, verdict.problems
    assert verdict.loaded_after_s == 3.0  # three polls of 1 s before the range arrived
    assert viewer.times == [("sim_time", content.opening_ns)]
    shares = {p.origin: p.share for p in verdict.plots}
    tested = {p.origin for p in content.plots if p.shown} - {"/run/margin"}
    assert {o for o, s in shares.items() if s is not None} == tested  # not hidden or behind
    assert all(shares[o] >= MIN_CURVE_SHARE for o in tested)


def test_check_fails_on_empty_plots_on_a_partial_load_and_on_missing_rows(recorded):
    path, _ = recorded
    content = read_content(path)
    loaded = [((), content.time_range_ns)]
    empty = _run_check(_ScriptedViewer(content, loaded, drawn=False), content)
    shown = sorted(p.origin for p in content.plots if p.shown)
    assert sorted(p.split()[1] for p in empty.problems if "is empty" in p) == shown
    static_only = _run_check(_ScriptedViewer(content, [((), None)]), content, timeout_s=30)
    assert static_only.problems == (
        f"after 30 s the timeline sim_time spanned None ns, the file spans "
        f"{content.time_range_ns} ns on sim_time",)
    no_timeline = _run_check(_ScriptedViewer(content, [((), "absent")]), content, 5)
    assert "the recording had no timeline sim_time" in no_timeline.problems[0]
    rows = dict(content.timed_rows, **{"/run/margin/margin_exact": 3})
    partial = _run_check(_ScriptedViewer(content, loaded, rows=rows), content, 5)
    assert partial.problems == (
        "after 5 s the viewer held fewer timed rows than the file for 1 entities: "
        f"/run/margin/margin_exact 3 of {content.timed_rows['/run/margin/margin_exact']}",)
