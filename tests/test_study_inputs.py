"""Studies never report a wrong result: inputs checked before the first episode, episodes that
cannot run stop the study, rows that know their study (set aside when bad, refused when of
another study), all through ``rfp-sim study`` in this process."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers.trajectories import min_jerk

import rfp_sim.study.episode as episode_module
from rfp_sim.cli import main as cli_main
from rfp_sim.errors import EpisodeError, RfpSimError, SimulationError
from rfp_sim.study import execute, make_spec, run_study
from rfp_sim.study.backends import DaskBackend
from rfp_sim.study.store import REJECTED, ROWS

STUDY = {"disturbance": "random", "params": {"peak_max": 400.0, "noise_std": 0.0},
         "episodes": 3, "seed": 5}


@pytest.fixture(scope="module")
def plan(tmp_path_factory, lwr) -> str:
    return str(min_jerk(lwr).save(tmp_path_factory.mktemp("plan") / "minjerk.npz"))


@pytest.fixture(scope="module")
def reference(plan, tmp_path_factory) -> Path:
    """The study run uninterrupted into a fresh folder."""
    out = tmp_path_factory.mktemp("reference")
    run_study(trajectories=[plan], out=out, **STUDY)
    return out


def _argv(plan: str, out: Path | str, *extra: str, seed: int = 5) -> list[str]:
    return ["study", "--traj", plan, "--disturbance", "random", "--set", "peak_max=400",
            "noise_std=0", "--episodes", "3", "--seed", str(seed), "--out", str(out),
            "--quiet", *extra]


def _run(argv: list[str], capsys) -> tuple[int, list[str]]:
    try:
        code = cli_main(argv)
    except SystemExit as stop:
        code = int(stop.code or 0)
    return code, capsys.readouterr().err.strip().splitlines()


def _rows(folder: Path) -> list[dict]:
    table = pq.read_table(folder / "episodes.parquet")
    return [{k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
            for r in table.to_pylist()]


# §1: every input checked before the first episode ------------------------------------------
@pytest.mark.parametrize(("disturbance", "options", "words"), [
    ("random", ["--set", "peak_max=-5"], ["peak_max must be a finite number >= 0"]),
    ("random", ["--set", "peak_min=200"], ["peak_min must not exceed peak_max"]),
    ("random", ["--set", "pushes=1.5"], ["pushes must be an integer", "got 1.5"]),
    ("random", ["--set", "pushes=1e9"], ["pushes must be an integer >= 0 and <= 10000"]),
    ("random", ["--sweep", "peak_max=100,2e6"], ["sweep peak_max=2000000.0", "<= 1e+06"]),
    ("random", ["--sweep", "peak_min=10,200"], ["peak_min must not exceed peak_max",
                                               "peak_min 200.0"]),
    ("random", ["--sweep", "pushes=0:2:0.5"], ["sweep pushes=0.5", "an integer"]),
    ("random", ["--sweep", "payload_kg=0,-1"], ["sweep payload_kg=-1.0", "payload_kg"]),
    ("impulse", ["--sweep", "center=0,5"], ["sweep point center=5.0", "outside the 1 s run"]),
    ("impulse", ["--set", "direction=400", "width=0"], ["width must be a finite number > 0"]),
    ("random", ["--episodes", "100000", "--sweep", "pushes=0:10:1"],
     ["1,000,000 episodes", "cap of 100,000", "--max-tasks"]),
    ("random", ["--episodes", "10", "--sweep", "pushes=0:10:1", "--max-tasks", "99"],
     ["100 episodes", "cap of 99"]),
    ("random", ["--set", "pushes=3", "pushes=4"], ["--set: pushes is given twice"]),
    ("random", ["--set", "pushes=3", "--sweep", "pushes=1,2"], ["both as a fixed parameter"]),
])
def test_bad_inputs_are_one_line_before_any_episode(plan, tmp_path, capsys, disturbance,
                                                    options, words):
    out = tmp_path / "out"
    code, err = _run(["study", "--traj", plan, "--disturbance", disturbance, *options,
                      "--out", str(out), "--quiet"], capsys)
    assert code == 2 and len(err) == 1, err
    for word in words:
        assert word in err[0], err[0]
    assert not out.exists()  # nothing ran, nothing written


@pytest.mark.parametrize("out", ["", "   "])
def test_an_empty_out_is_refused(plan, tmp_path, capsys, monkeypatch, out):
    monkeypatch.chdir(tmp_path)
    code, err = _run(_argv(plan, out), capsys)
    assert code == 2 and len(err) == 1 and "argument --out: must name a directory" in err[0]
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(RfpSimError, match="must be a directory's name"):
        run_study(trajectories=[plan], out=out, **STUDY)


@pytest.mark.parametrize(("values", "episodes"), [(3, 2), (1, 5), (4, 1)])
def test_the_task_cap_is_plans_times_points_times_episodes(plan, values, episodes):
    sweep = {"pushes": list(range(values))}
    total = values * episodes  # one plan
    with pytest.raises(RfpSimError, match=f"{total:,} episodes"):
        make_spec(trajectories=[plan], disturbance="random", sweep=sweep, episodes=episodes,
                  max_tasks=total - 1)
    spec = make_spec(trajectories=[plan], disturbance="random", sweep=sweep,
                     episodes=episodes, max_tasks=total)
    assert len(spec.tasks()) == spec.task_count == total


# §1: an episode that cannot run stops the study --------------------------------------------
@pytest.mark.parametrize(("error", "workers"), [
    (SimulationError("disturbance must give finite (K, 3) forces"), 1),
    (FloatingPointError("overflow encountered in multiply"), 1),
    (np.linalg.LinAlgError("Singular matrix"), 1),
    (np.linalg.LinAlgError("Singular matrix"), 2),
])
def test_an_episode_error_stops_the_study_and_resuming_completes_it(
        plan, reference, tmp_path, capsys, monkeypatch, error, workers):
    broken = "minjerk/0/1"
    real = episode_module._parts_for

    def parts_for(task):
        if task.key == broken:
            raise error
        return real(task)

    monkeypatch.setattr(episode_module, "_parts_for", parts_for)
    out = tmp_path / "study"
    argv = _argv(plan, out, "--workers", str(workers))
    code, err = _run(argv, capsys)
    assert code == 2 and len(err) == 1, err
    for word in (f"episode {broken}", "could not run", type(error).__name__, str(error),
                 "the study stopped", f"kept in {out}", "resume"):
        assert word in err[0], err[0]
    rows = out / ROWS  # (two workers may stop before any row is finished)
    kept = [json.loads(x) for x in rows.read_text().splitlines()] if rows.exists() else []
    assert broken not in {r["key"] for r in kept}  # an error is never a row
    expected = {r["key"]: r for r in _rows(reference)}
    assert all(expected[r["key"]] == r for r in _rows(out))
    monkeypatch.setattr(episode_module, "_parts_for", real)
    code, err = _run(argv, capsys)
    assert code == 0 and err == []
    assert _rows(out) == _rows(reference)


def test_an_episode_error_on_dask_stops_the_study(plan, reference, tmp_path, monkeypatch):
    """The same on a Dask cluster (threads, so the patched episode is the one that runs)."""
    real = episode_module._parts_for

    def parts_for(task):
        if task.key == "minjerk/0/2":
            raise SimulationError("disturbance must give finite (K, 3) forces")
        return real(task)

    monkeypatch.setattr(episode_module, "_parts_for", parts_for)
    spec = make_spec(trajectories=[plan], **STUDY)
    out = tmp_path / "dask"
    with pytest.raises(EpisodeError, match=r"episode minjerk/0/2 .* could not run: "
                                           r"SimulationError"):
        execute(spec, out, DaskBackend(local_workers=1, processes=False))
    expected = {r["key"]: r for r in _rows(reference)}
    assert all(expected[r["key"]] == r for r in _rows(out))
    assert "minjerk/0/2" not in {r["key"] for r in _rows(out)}


# §2: rows know their study -----------------------------------------------------------------
def test_rows_carry_the_studys_fingerprint(plan, reference):
    fingerprint = make_spec(trajectories=[plan], **STUDY).fingerprint()
    assert {r["study"] for r in _rows(reference)} == {fingerprint}


def test_rows_of_another_study_are_refused_naming_both(plan, reference, tmp_path, capsys):
    mine = make_spec(trajectories=[plan], **STUDY).fingerprint()
    theirs = make_spec(trajectories=[plan], **{**STUDY, "seed": 6}).fingerprint()
    out = tmp_path / "copied"
    out.mkdir()
    shutil.copy(reference / ROWS, out / ROWS)  # the seed-5 rows, without their study.json
    before = (out / ROWS).read_bytes()
    code, err = _run(_argv(plan, out, seed=6), capsys)
    assert code == 2 and len(err) == 1, err
    assert f"row of study {mine[:12]}, not of this study {theirs[:12]}" in err[0], err[0]
    assert (out / ROWS).read_bytes() == before and sorted(p.name for p in out.iterdir()) == [ROWS]
    code, err = _run(_argv(plan, reference, seed=6), capsys)  # with its study.json
    assert code == 2 and len(err) == 1, err
    assert f"holds study {mine[:12]}, not this study {theirs[:12]}" in err[0], err[0]
    assert "seed 5 -> 6" in err[0], err[0]


def _corrupt(case: str, rows: list[str]) -> tuple[list[str], str | None]:
    """(new lines, the bad line's text or None for a cut-short last line); rows are JSON."""
    second = json.loads(rows[1])
    if case == "garbage":
        return [rows[0], "{not json", *rows[1:]], "{not json"
    if case == "cut-short":
        return [*rows[:-1], rows[-1][: len(rows[-1]) // 2]], None
    bad = {"key-only": {"key": second["key"]},
           "wrong-type": {**second, "failed": "yes"},
           "wrong-seed": {**second, "seed": second["seed"] + 1},
           "unknown-column": {**second, "colour": "red"},
           "no-fingerprint": {k: v for k, v in second.items() if k != "study"},
           "not-an-episode": {**second, "key": "minjerk/0/99"}}[case]
    text = json.dumps(bad)
    return [rows[0], text, *rows[2:]], text


@pytest.mark.parametrize("case", ["key-only", "wrong-type", "wrong-seed", "unknown-column",
                                  "no-fingerprint", "not-an-episode", "garbage", "cut-short"])
def test_bad_rows_are_set_aside_and_computed_again(plan, reference, tmp_path, capsys, case):
    out = tmp_path / "study"
    shutil.copytree(reference, out)
    lines, bad = _corrupt(case, (out / ROWS).read_text().splitlines())
    (out / ROWS).write_text("\n".join(lines) + ("\n" if bad is not None else ""))
    code, err = _run(_argv(plan, out), capsys)
    assert code == 0
    if bad is None:  # a kill's cut-short line: set aside without a word
        assert err == []
    else:
        assert len(err) == 1 and "warning: 1 line of" in err[0], err
        assert f"set aside in {out / REJECTED} and computed again" in err[0], err[0]
        assert bad in (out / ROWS).read_text().splitlines()  # never deleted
    rejected = [json.loads(x) for x in (out / REJECTED).read_text().splitlines()]
    assert [r["text"] for r in rejected] == [bad if bad is not None else lines[-1]]
    assert _rows(out) == _rows(reference)
    after = (out / ROWS).read_bytes()
    code, err = _run(_argv(plan, out), capsys)  # once set aside, never again reported
    assert code == 0 and err == [] and (out / ROWS).read_bytes() == after
