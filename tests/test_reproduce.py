"""``rfp-sim reproduce``: the report is complete, its JSON is what its README prints, a re-run
reuses every plan, and bad options end in one line.

The report runs once per module on a smaller settings than ``--quick`` (fewer intervals and
instants; the same sections and figures) with the plan cache in a temporary folder and the
solver wrapped by a counter, then again on the warm cache.
"""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest
from helpers.oracles import lp_radius, mujoco_inverse_dynamics

import planners.cache as plan_cache
from rfp_sim.cli import main
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import cached_robot
from rfp_sim.reproduce import plans
from rfp_sim.reproduce.report import SECTION_MODULES, cell_text, run_report
from rfp_sim.reproduce.section import Context

TINY = plans.Settings(intervals=3, objectives=("gA", "gD", "gE"),
                      payloads_kg=(0.0, plans.PAYLOAD_KG), gf_direction=plans.FRONT,
                      impulse_directions=(plans.FRONT,), validation_objectives=("gE",),
                      validation_directions=2)
# the sections of this branch (solvers and timings are tested on their own)
MINE = tuple(m for m in SECTION_MODULES if m[1] not in ("solvers", "timings")
             and importlib.util.find_spec(str(m[0])) is not None)


def _broken(ctx: Context):
    raise RfpSimError("a section that fails with a reason")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """Two runs (cold, warm cache) of the report; the solves counted in each."""
    mp = pytest.MonkeyPatch()
    root = tmp_path_factory.mktemp("reproduce")
    mp.setenv("XDG_CACHE_HOME", str(root / "xdg"))
    mp.setattr(plans, "QUICK", TINY)
    cached_robot.cache_clear()
    solves: list[str] = []
    real = plan_cache.solve

    def counted(problem, robot, **kw):
        solves.append(problem.objective)
        return real(problem, robot, **kw)

    mp.setattr(plan_cache, "solve", counted)
    modules = (*MINE, (_broken, "broken", "A broken section"))
    runs = []
    for name in ("cold", "warm"):
        before = len(solves)
        ctx = Context(out_dir=root / name, quick=True, robot="kuka_lwr4")
        runs.append((run_report(ctx, quiet=True, modules=modules), len(solves) - before))
    yield runs
    mp.undo()


def test_report_has_readme_figures_json_and_csv(report):
    (result, solves), _ = report
    out = result.readme.parent
    readme = result.readme.read_text()
    data = json.loads((out / "results.json").read_text())
    assert solves > 0
    figures = [f for s in data["sections"] for f in s["figures"]]
    assert {"fig7_margins.png", "fig8_gd_vs_ge.png", "fig9_impulse_profile.png",
            "fig10_torques_1.png", "validation_scatter.png", "model_dependence.png"} \
        <= set(figures)
    for name in figures:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in readme
    for sec in data["sections"]:
        for key in sec["tables"]:
            assert (out / f"{key}.csv").is_file()
    broken = next(s for s in data["sections"] if s["key"] == "broken")
    assert broken["status"] == "not run" and "fails with a reason" in readme
    assert all(s["status"] == "ok" for s in data["sections"] if s["key"] != "broken")


def _markdown_tables(readme: str) -> dict[str, list[list[str]]]:
    """Title -> body rows of every table the README prints (cells as printed)."""
    tables, lines = {}, readme.splitlines()
    for i, line in enumerate(lines):
        m = re.fullmatch(r"\*\*(.+)\*\*", line)
        if m and i + 3 < len(lines) and lines[i + 2].startswith("|"):
            body = []
            for row in lines[i + 4:]:
                if not row.startswith("|"):
                    break
                body.append([c.strip() for c in re.split(r"(?<!\\)\|", row)[1:-1]])
            tables[m.group(1)] = body
    return tables


def test_json_numbers_are_what_the_readme_prints(report):
    (result, _), _ = report
    data = json.loads((result.readme.parent / "results.json").read_text())
    printed = _markdown_tables(result.readme.read_text())
    count = 0
    for sec in data["sections"]:
        for table in sec["tables"].values():
            body = printed[table["title"]]
            assert len(body) == len(table["rows"])
            for row, cells in zip(table["rows"], body, strict=True):
                for fmt, value, cell in zip(table["formats"], row, cells, strict=True):
                    assert cell_text(fmt, value) == cell
                    if isinstance(value, float) and "f}" in fmt:
                        digits = int(re.search(r"\.(\d+)f", fmt).group(1))
                        assert abs(float(cell) - value) <= 0.5 * 10.0 ** -digits + 1e-12
                    count += 1
    assert count > 50


def test_margins_are_the_lp_balls_of_the_cached_plan(report):
    """The exact node margins of g_E with 2 kg equal an LP's largest ball at the plan's node
    torques (the last node's holding torque from MuJoCo), and the table's node mean is theirs."""
    (result, _), _ = report
    data = json.loads((result.readme.parent / "results.json").read_text())
    sec = next(s for s in data["sections"] if s["key"] == "margins_along_motion")
    robot = cached_robot("kuka_lwr4", plans.PAYLOAD_KG)
    traj = plans.report_plan(robot, "gE", TINY.intervals)
    rest = mujoco_inverse_dynamics(robot, traj.q[-1], 0 * traj.q[-1], 0 * traj.q[-1])
    lim = robot.limits
    lp = [lp_radius(robot.ee_jacobian(q), tau, lim.tau_min, lim.tau_max)
          for q, tau in zip(traj.q, [*traj.tau, rest], strict=True)]
    np.testing.assert_allclose(sec["data"]["nodes"]["2/gE/exact"]["margin_n"], lp, rtol=1e-6)
    row = next(r for r in sec["tables"]["fig7_margins"]["rows"]
               if r[0] == plans.PAYLOAD_KG and r[1] == "gE" and r[2] == "exact")
    np.testing.assert_allclose(row[4], np.mean(lp), rtol=1e-6)


def _lp_node_margins(robot, traj) -> np.ndarray:
    rest = mujoco_inverse_dynamics(robot, traj.q[-1], 0 * traj.q[-1], 0 * traj.q[-1])
    lim = robot.limits
    return np.array([lp_radius(robot.ee_jacobian(q), tau, lim.tau_min, lim.tau_max)
                     for q, tau in zip(traj.q, [*traj.tau, rest], strict=True)])


def test_model_dependence_runs_on_the_cad_inertials(report):
    """The model section's row for kuka_lwr4_isir is that model's: its g_E − g_D mean equals
    LPs on the CAD-inertial arm's cached plans, and differs from the estimated arm's."""
    (result, _), _ = report
    data = json.loads((result.readme.parent / "results.json").read_text())
    sec = next(s for s in data["sections"] if s["key"] == "model_dependence")
    rows = sec["tables"]["model_dependence"]["rows"]
    assert {r[0] for r in rows} == {"kuka_lwr4", "kuka_lwr4_isir", "kuka_iiwa14"}
    gain = {}
    for name in ("kuka_lwr4", "kuka_lwr4_isir"):
        robot = cached_robot(name, 0.0)
        d = (_lp_node_margins(robot, plans.report_plan(robot, "gE", TINY.intervals))
             - _lp_node_margins(robot, plans.report_plan(robot, "gD", TINY.intervals)))
        gain[name] = d.mean()
        row = next(r for r in rows if r[0] == name and r[1] == 0.0 and r[2] == "exact")
        np.testing.assert_allclose(row[6], gain[name], rtol=1e-6)
    assert abs(gain["kuka_lwr4"] - gain["kuka_lwr4_isir"]) > 0.1


def test_rerun_reuses_every_plan_and_gives_the_same_report(report):
    (cold, _), (warm, solves) = report
    assert solves == 0

    def body(path: Path) -> str:
        return path.read_text().split("\n", 3)[3]  # without the header line's wall time

    assert body(warm.readme) == body(cold.readme)
    a, b = (json.loads((r.readme.parent / "results.json").read_text()) for r in (cold, warm))
    assert a["sections"] == b["sections"]


@pytest.mark.parametrize("argv, words", [
    (["--workers", "0"], "--workers"),
    (["--robot", "no_such_arm"], "no_such_arm"),
    (["--quick", "--bogus"], "--bogus"),
    (["--robot", "planar_3dof"], "no whiteboard"),
])
def test_bad_options_are_one_line_and_exit_2(argv, words, tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path / "r"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err
    assert not (tmp_path / "r" / "README.md").exists()


@pytest.mark.parametrize("out", ["file", ""])
def test_out_that_is_a_file_or_empty_is_refused(out, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file").write_text("x")
    assert main(["reproduce", "--out", out, "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--out" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_validation_flags_every_optimistic_prediction(report):
    """In the report's own validation (bisection in MuJoCo beside each prediction): under the
    stiff loop and the slow ramp every static prediction no check flags is within 2 % of the
    bisected onset; pinv is never below static (the zonotope contains the exact set); every
    prediction more than 2 % optimistic carries a flag; the plan's range headroom is reported
    and lies inside its range."""
    (result, _), _ = report
    data = json.loads((result.readme.parent / "results.json").read_text())
    section = next(s for s in data["sections"] if s["key"] == "validation")
    table = section["tables"]["validation_onsets"]
    rows = [dict(zip(table["columns"], r, strict=True)) for r in table["rows"]]
    quasi = [r for r in rows if (r["controller"], r["push"]) == ("stiff", "ramp")]
    assert quasi
    for r in quasi:
        if r["static flags"] == "ok":
            assert abs(r["static [N]"] / r["measured [N]"] - 1.0) < 0.02
    for r in rows:
        assert r["pinv [N]"] >= r["static [N]"] * (1 - 1e-9)
        for method in ("static", "pinv", "linear"):
            if r[f"{method} [N]"] > 1.02 * r["measured [N]"]:
                assert r[f"{method} flags"] != "ok", (r, method)
    headroom = section["tables"]["validation_range_headroom"]["rows"]
    assert [r[0] for r in headroom] == ["gE"] and 0.0 <= headroom[0][1] < np.pi
