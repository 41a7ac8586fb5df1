"""``rfp-sim reproduce``: the report is complete, its JSON is what its README prints, its claim
table is what an independent recomputation from the saved plans gives, a re-run reuses every
plan, and bad options end in one line.

The report runs once on a smaller setting than ``--quick`` (N = 3, fewer objectives, starts
and instants; the same sections and figures, §7.1 and §7.4 tested on their own) with the plan
cache in a temporary folder and the solvers wrapped by a counter, then again on the warm
cache.
"""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers.oracles import (
    lp_radius,
    mujoco_inverse_dynamics,
    mujoco_site_jacobian,
    pinv_radius,
)

import rfp_sim.planners.cache as plan_cache
import rfp_sim.reproduce.perturbed_starts as perturbed
from rfp_sim.cli import main
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import cached_robot
from rfp_sim.plan.demo_push import demo_push
from rfp_sim.reproduce import plans
from rfp_sim.reproduce.claims import CLAIMS
from rfp_sim.reproduce.improvement import PAPER_IMPROVEMENT_N
from rfp_sim.reproduce.report import SECTION_MODULES, cell_text, run_report
from rfp_sim.reproduce.rules import count_rule, pair_rule
from rfp_sim.reproduce.section import Context

TINY = replace(plans.QUICK, intervals=3, objectives=("gA", "gC", "gD", "gE"),
               solvers=("ipopt",), impulse_directions=(plans.FRONT,), perturbed_starts=2,
               solve_repeats=1, objective_repeats=2, operation_repeats=1,
               validation_objectives=("gE",), validation_directions=2)
# §7.1 and §7.4 have their own tests
MINE = tuple(m for m in SECTION_MODULES if m[1] not in ("solvers", "timings"))
COMPARED = ("gA", "gC", "gD", "gE")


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

    def counting(real):
        def counted(problem, robot, **kw):
            solves.append(problem.objective)
            return real(problem, robot, **kw)
        return counted

    mp.setattr(plan_cache, "solve", counting(plan_cache.solve))
    mp.setattr(perturbed, "solve", counting(perturbed.solve))
    modules = (*MINE, (_broken, "broken", "A broken section"))
    runs = []
    for name in ("cold", "warm"):
        before = len(solves)
        ctx = Context(out_dir=root / name, quick=True, robot="kuka_lwr4")
        runs.append((run_report(ctx, quiet=True, modules=modules), len(solves) - before))
    yield runs
    mp.undo()


def _data(result) -> dict:
    return json.loads((result.readme.parent / "results.json").read_text())


def _section(data: dict, key: str) -> dict:
    return next(s for s in data["sections"] if s["key"] == key)


def _rows(sec: dict, table: str) -> list[dict]:
    t = sec["tables"][table]
    return [dict(zip(t["columns"], r, strict=True)) for r in t["rows"]]


def _verdict(data: dict, key: str, pipeline: str) -> dict:
    return next(v for s in data["sections"] for v in s["verdicts"]
                if v["key"] == key and v["pipeline"] == pipeline)


def test_report_has_summary_readme_figures_json_and_csv(report):
    (result, solves), _ = report
    out = result.readme.parent
    readme = result.readme.read_text()
    data = _data(result)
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
    broken = _section(data, "broken")
    assert broken["status"] == "not run" and "fails with a reason" in readme
    assert all(s["status"] == "ok" for s in data["sections"] if s["key"] != "broken")
    # the summary comes first, and every verdict line of this quick run says N differs
    assert readme.index("## Summary") < readme.index("## §7.2.1")
    decided = [v for s in data["sections"] for v in s["verdicts"] if v["outcome"] != "not run"]
    assert decided and all("N = 3, not the paper's 10" in v["evidence"] for v in decided)
    # §7.1 and §7.4 were not in this run: their claims are "not run" with the reason
    assert _verdict(data, "ip_faster", "")["outcome"] == "not run"


def test_summary_counts_are_the_cells_of_its_claim_table(report):
    """The count line under the summary equals a recount of the table's two verdict columns
    as printed, and the JSON has one verdict per claim and pipeline (so no cell hides one)."""
    (result, _), _ = report
    readme = result.readme.read_text()
    summary = readme[readme.index("## Summary"):readme.index("\n## ", readme.index("## Summary")
                                                             + 3)]
    rows = [line for line in summary.splitlines() if line.startswith("| ")][1:]  # no header
    cells = [c.strip().strip("*") for row in rows
             for c in re.split(r"(?<!\\)\|", row)[1:-1][5:7]]
    line = re.search(r"Verdicts in this table \((\d+) claims[^)]*\): (.+)\.", summary)
    assert line and int(line.group(1)) == len(rows)
    printed = {o: int(n) for n, o in re.findall(r"(\d+) (holds|partly|fails|not run)",
                                                 line.group(2))}
    assert printed == {o: cells.count(o) for o in ("holds", "partly", "fails", "not run")}
    data = _data(result)
    pairs = [(v["key"] or v["claim"], v["pipeline"]) for s in data["sections"]
             for v in s["verdicts"]]
    assert len(pairs) == len(set(pairs))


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
    data = _data(result)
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


def _node_margins(robot, traj, method: str) -> np.ndarray:
    """Node margins by the oracles: an LP (exact) or a scipy hull (pinv), at the plan's
    torques and MuJoCo's holding torque at the last node."""
    rest = mujoco_inverse_dynamics(robot, traj.q[-1], 0 * traj.q[-1], 0 * traj.q[-1])
    lim = robot.limits
    oracle = lp_radius if method == "exact" else pinv_radius
    return np.array([oracle(mujoco_site_jacobian(robot, q), tau, lim.tau_min, lim.tau_max)
                     for q, tau in zip(traj.q, [*traj.tau, rest], strict=True)])


@pytest.fixture(scope="module")
def recomputed(report, tmp_path_factory):
    """Node margins of every Fig. 7 plan, recomputed from the saved plans by the oracles."""
    (result, _), _ = report
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(result.readme.parent.parent / "xdg"))
        for pipeline in TINY.pipelines():
            for kg in TINY.payloads_kg:
                robot = cached_robot("kuka_lwr4", kg)
                for o in COMPARED:
                    traj = plans.plan_of(robot, o, pipeline, TINY.intervals)  # the saved plan
                    out[pipeline.name, kg, o] = (traj, _node_margins(robot, traj,
                                                                     pipeline.polytope))
    return out


def test_fig7_claims_follow_from_the_saved_plans(report, recomputed):
    """The table's node margins are the oracles'; g_E's area verdict (paper pipeline: the
    trapezoid through the nodes) and footnote 5 follow from them by their rules."""
    (result, _), _ = report
    data = _data(result)
    rows = _rows(_section(data, "margins_along_motion"), "fig7_margins")
    for (name, kg, o), (_, nodes) in recomputed.items():
        method = next(p.polytope for p in TINY.pipelines() if p.name == name)
        row = next(r for r in rows if (r["pipeline"], r["payload [kg]"], r["objective"],
                                       r["method"]) == (name, kg, o, method))
        # 1e-6: closed-form radii against HiGHS and qhull on the same node states
        assert row["node mean [N]"] == pytest.approx(nodes.mean(), rel=1e-6)
        assert row["first node [N]"] == pytest.approx(nodes[0], rel=1e-6)
    ranges = _rows(_section(data, "margins_along_motion"), "joint_range_between_nodes")
    for (name, kg, o), (traj, _) in recomputed.items():
        lim = cached_robot("kuka_lwr4", kg).limits
        row = next(r for r in ranges if (r["pipeline"], r["payload [kg]"], r["objective"])
                   == (name, kg, o))
        at_nodes = np.maximum(traj.q - lim.q_max, lim.q_min - traj.q).max()
        assert row["at the nodes [rad]"] == pytest.approx(at_nodes, abs=1e-12)  # same floats
        assert row["along the motion [rad]"] >= at_nodes - 1e-12  # the nodes are on it
    wins = 0
    for kg in TINY.payloads_kg:
        auc = {o: float(np.sum(0.5 * np.diff(recomputed["paper", kg, o][0].t)
                               * (recomputed["paper", kg, o][1][1:]
                                  + recomputed["paper", kg, o][1][:-1]))) for o in COMPARED}
        wins += max(auc, key=auc.__getitem__) == "gE"
    assert _verdict(data, "ge_most_robust", "paper")["outcome"] == count_rule(
        wins, len(TINY.payloads_kg))
    for name in ("paper", "ours"):
        first = {o: recomputed[name, plans.PAYLOAD_KG, o][1][0] for o in COMPARED}
        expected = "holds" if max(first, key=first.__getitem__) == "gC" else "fails"
        assert _verdict(data, "gc_best_first_node", name)["outcome"] == expected


def test_fig8_claims_follow_from_the_saved_plans(report, recomputed, monkeypatch):
    """g_E − g_D of the default and the perturbed starts, recomputed by the oracles from the
    saved plans, gives the table's means and both verdicts by their rules."""
    (result, _), _ = report
    monkeypatch.setenv("XDG_CACHE_HOME", str(result.readme.parent.parent / "xdg"))
    data = _data(result)
    rows = _rows(_section(data, "improvement"), "fig8_improvement")
    for pipeline in TINY.pipelines():
        ahead, size = [], []
        for kg in TINY.payloads_kg:
            robot = cached_robot("kuka_lwr4", kg)
            mean = float(np.mean(recomputed[pipeline.name, kg, "gE"][1]
                                 - recomputed[pipeline.name, kg, "gD"][1]))
            starts = []
            for k in range(1, TINY.perturbed_starts + 1):
                pair = [perturbed.perturbed_plan(robot, o, pipeline, TINY.intervals, k)
                        for o in ("gD", "gE")]  # from the cache: the counted solves say so
                if None not in pair:
                    m = [_node_margins(robot, p, pipeline.polytope) for p in pair]
                    starts.append(float(np.mean(m[1] - m[0])))
            row = next(r for r in rows if (r["pipeline"], r["payload [kg]"])
                       == (pipeline.name, kg))
            assert row["mean over nodes [N]"] == pytest.approx(mean, rel=1e-6, abs=1e-6)
            assert row["starts converged"] == len(starts)
            ahead.append(mean > 0 and all(s > 0 for s in starts))
            paper = PAPER_IMPROVEMENT_N[kg]
            size.append(abs(mean - paper[0]) <= paper[1])
        assert _verdict(data, "ge_beats_gd", pipeline.name)["outcome"] == pair_rule(*ahead)
        assert _verdict(data, "ge_gd_size", pipeline.name)["outcome"] == pair_rule(*size)


def test_fig10_claims_follow_from_the_saved_plans(report, monkeypatch):
    """Eq. 2 at the nodes with MuJoCo's Jacobians and holding torque gives the table's static
    peaks and the impulse verdicts by their rules."""
    from rfp_sim.reproduce.impulse import CENTER_S, PEAK_N, WIDTH_S2

    (result, _), _ = report
    monkeypatch.setenv("XDG_CACHE_HOME", str(result.readme.parent.parent / "xdg"))
    data = _data(result)
    rows = _rows(_section(data, "impulse"), "fig10_impulse")
    robot = cached_robot("kuka_lwr4", 0.0)
    lim = robot.limits
    cone = TINY.impulse_directions[0]
    for pipeline in TINY.pipelines():
        peak = {}
        for name in ("gE", "gF"):
            traj = plans.plan_of(robot, name, pipeline, TINY.intervals, cone=cone)
            rest = mujoco_inverse_dynamics(robot, traj.q[-1], 0 * traj.q[-1], 0 * traj.q[-1])
            for sense, sign in (("planned", 1.0), ("opposite", -1.0)):
                f = sign * PEAK_N * np.exp(-(traj.t - traj.t[0] - CENTER_S) ** 2 / WIDTH_S2)
                tau = np.array([t - mujoco_site_jacobian(robot, q).T @ (fk * cone.force_unit())
                                for q, t, fk in zip(traj.q, [*traj.tau, rest], f, strict=True)])
                ratio = (tau - 0.5 * (lim.tau_max + lim.tau_min)) / (
                    0.5 * (lim.tau_max - lim.tau_min))
                peak[sense, name] = float(np.abs(ratio).max())
                row = next(r for r in rows if (r["pipeline"], r["push"], r["plan"])
                           == (pipeline.name, sense, name))
                assert row["static peak"] == pytest.approx(peak[sense, name], rel=1e-9)
        both = (peak["planned", "gF"] < peak["planned", "gE"]
                and peak["opposite", "gF"] > peak["opposite", "gE"])
        assert _verdict(data, "gf_less_torque", pipeline.name)["outcome"] == count_rule(
            int(both), 1)
        assert _verdict(data, "gf_opposite_exceeds", pipeline.name)["outcome"] == count_rule(
            int(peak["opposite", "gF"] > 1.0), 1)
        inside = sum(peak[s, "gE"] <= 1.0 for s in ("planned", "opposite"))
        assert _verdict(data, "ge_within_limits", pipeline.name)["outcome"] == count_rule(
            inside, 2)


def test_demo_claim_is_tested_on_the_rule_direction(report, monkeypatch):
    """The demo section pushes along the direction the rule gives on the saved plans, and its
    verdict follows from its table by the rule of the claim."""
    from rfp_sim.reproduce.demo_check import PEAK_N

    (result, _), _ = report
    monkeypatch.setenv("XDG_CACHE_HOME", str(result.readme.parent.parent / "xdg"))
    data = _data(result)
    sec = _section(data, "demo")
    robot = cached_robot("kuka_lwr4", 0.0)
    a, e = (plans.report_plan(robot, o, TINY.intervals) for o in ("gA", "gE"))
    np.testing.assert_allclose(sec["data"]["direction_world"],
                               demo_push(robot, a, e).direction_world, atol=1e-9)
    rows = {r["plan"]: r for r in _rows(sec, "demo_push")}
    predicted = (rows["gA"]["exact margin over the push [N]"] < PEAK_N
                 <= rows["gE"]["exact margin over the push [N]"])
    closed = rows["gA"]["% steps saturated"] > 0 and rows["gE"]["% steps saturated"] == 0
    assert _verdict(data, "demo_push", "ours")["outcome"] == pair_rule(predicted, closed)


def test_deviation_effects_are_re_plans_with_one_choice_changed(report, recomputed,
                                                                monkeypatch):
    """The polytope row's changed value is g_E − g_D of the base with the exact polytope, by
    the LP oracle on the saved plans; its base value is the paper pipeline's."""
    (result, _), _ = report
    monkeypatch.setenv("XDG_CACHE_HOME", str(result.readme.parent.parent / "xdg"))
    rows = _rows(_section(_data(result), "deviations"), "deviations")
    row = next(r for r in rows if r["choice"] == "polytope (objective and evaluation)")
    base, _ = TINY.pipelines()  # the quick paper pipeline has exact derivatives: the base
    changed = replace(base, polytope="exact")
    for kg in TINY.payloads_kg:
        robot = cached_robot("kuka_lwr4", kg)
        m = [_node_margins(robot, plans.plan_of(robot, o, changed, TINY.intervals), "exact")
             for o in ("gD", "gE")]
        assert row[f"g_E − g_D changed {kg:g} kg [N]"] == pytest.approx(
            float(np.mean(m[1] - m[0])), rel=1e-6, abs=1e-6)
        base_gain = float(np.mean(recomputed["paper", kg, "gE"][1]
                                  - recomputed["paper", kg, "gD"][1]))
        assert row[f"g_E − g_D base {kg:g} kg [N]"] == pytest.approx(base_gain, rel=1e-6,
                                                                      abs=1e-6)


def test_model_dependence_runs_on_the_cad_inertials(report):
    """The model section's row for kuka_lwr4_isir is that model's: its g_E − g_D mean equals
    LPs on the CAD-inertial arm's cached plans, and differs from the estimated arm's."""
    (result, _), _ = report
    data = _data(result)
    sec = _section(data, "model_dependence")
    rows = sec["tables"]["model_dependence"]["rows"]
    assert {r[0] for r in rows} == {"kuka_lwr4", "kuka_lwr4_isir", "kuka_iiwa14"}
    gain = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(result.readme.parent.parent / "xdg"))
        for name in ("kuka_lwr4", "kuka_lwr4_isir"):
            robot = cached_robot(name, 0.0)
            d = (_node_margins(robot, plans.report_plan(robot, "gE", TINY.intervals), "exact")
                 - _node_margins(robot, plans.report_plan(robot, "gD", TINY.intervals),
                                 "exact"))
            gain[name] = d.mean()
            row = next(r for r in rows if r[0] == name and r[1] == 0.0 and r[2] == "exact")
            np.testing.assert_allclose(row[6], gain[name], rtol=1e-6)
    assert abs(gain["kuka_lwr4"] - gain["kuka_lwr4_isir"]) > 0.1
    keys = {v["key"] for v in sec["verdicts"]}
    assert {"model:kuka_lwr4", "generalizes", "inertials"} <= keys


def test_rerun_reuses_every_plan_and_gives_the_same_report(report):
    (cold, _), (warm, solves) = report
    assert solves == 0

    def body(path: Path) -> str:
        return path.read_text().split("\n", 3)[3]  # without the header line's wall time

    assert body(warm.readme) == body(cold.readme)
    a, b = (_data(r) for r in (cold, warm))
    assert a["sections"] == b["sections"]


def test_every_claim_has_its_words_and_rule_in_the_readme(report):
    (result, _), _ = report
    readme = result.readme.read_text()
    from rfp_sim.reproduce.claims import CLAIM_SPECS

    for claim in CLAIM_SPECS.values():
        assert claim.rule.replace("|", "\\|") in readme
        assert claim.quote[:60].replace("|", "\\|") in readme
    assert set(CLAIMS) == set(CLAIM_SPECS)


@pytest.mark.parametrize("argv, words", [
    (["--workers", "0"], "--workers"),
    (["--robot", "no_such_arm"], "no_such_arm"),
    (["--quick", "--bogus"], "--bogus"),
    (["--robot", "planar_3dof"], "no whiteboard"),
    (["--sections", "7.1,fig99"], "'fig99'; valid names: 7.1, table1"),
    (["--sections", ","], "--sections"),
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
    section = _section(_data(result), "validation")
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


def test_sections_are_named_by_the_paper_or_by_key():
    from rfp_sim.reproduce.report import select_sections

    assert select_sections(["7.1", "fig8"]) == ("solvers", "improvement", "verdicts")
    assert select_sections(["7.2"]) == ("margins_along_motion", "improvement", "verdicts")
    assert select_sections(["table4", "models", "demo"]) == ("timings", "demo",
                                                             "model_dependence", "verdicts")
    with pytest.raises(RfpSimError, match=r"unknown 'fig99'; valid names: 7\.1"):
        select_sections(["fig99"])
