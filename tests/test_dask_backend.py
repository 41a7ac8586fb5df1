"""Dask backend failures in one line: bad addresses and scheduler files refused before any
work, an unreachable scheduler within the connect timeout and with no study folder, a lost
scheduler resumable (exit 75), dying or mismatched workers named, Dask's loggers restored."""

from __future__ import annotations

import json
import logging
import socket
from pathlib import Path

import pytest

from rfp_sim.cli import main as cli_main
from rfp_sim.errors import ResumableError, RfpSimError, RfpSimWarning
from rfp_sim.process.interrupts import guarded
from rfp_sim.study.dask_address import scheduler_address
from rfp_sim.study.dask_backend import DaskBackend, dask_log_level

PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"


@pytest.mark.parametrize("address, words", [
    ("nonsense:::", "not a scheduler address (invalid address"),
    ("http://127.0.0.1:8787", "is the dashboard, not the scheduler"),
    ("https://cluster.example:8787/status", "is the dashboard, not the scheduler"),
    ("10.0.0.5", "missing port number"),
    ("tcp://host", "missing port number"),
    ("tcp://host:99999", "port 99999 is not in 1..65535"),
    ("tcp://:8786", "no host"),
    ("gopher://host:70", "unknown address scheme 'gopher'"),
    ("  ", "empty"),
    ("missing-scheduler.json", "no such scheduler file"),
])
def test_bad_addresses_are_refused_without_the_network(address, words):
    with pytest.raises(RfpSimError, match="--dask-scheduler") as err:
        DaskBackend(scheduler=address)
    assert words in str(err.value)


@pytest.mark.parametrize("content, words", [
    ("not json", "cannot read it as a scheduler file"),
    (json.dumps({"type": "Scheduler", "id": "x"}), 'no "address" in it'),
    (json.dumps(["tcp://127.0.0.1:8786"]), 'no "address" in it'),
    (json.dumps({"address": "http://127.0.0.1:8787"}), "is the dashboard"),
])
def test_bad_scheduler_files_are_named(content, words, tmp_path):
    path = tmp_path / "scheduler.json"
    path.write_text(content)
    with pytest.raises(RfpSimError) as err:
        scheduler_address(str(path))
    assert words in str(err.value)


def test_a_scheduler_file_gives_its_address(tmp_path):
    path = tmp_path / "scheduler.json"  # what dask scheduler --scheduler-file writes
    path.write_text(json.dumps({"type": "Scheduler", "id": "Scheduler-1",
                                "address": "tcp://10.1.2.3:8786", "services": {"dashboard": 8787},
                                "started": 1.0, "workers": {}}))
    found = scheduler_address(str(path))
    assert found.address == "tcp://10.1.2.3:8786"
    assert str(path) in found.source and DaskBackend(scheduler=str(path)).scheduler == str(path)


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "127.0.0.1:8786",
                                     "tcp://[::1]:8786", "tls://scheduler.cluster:8786"])
def test_good_addresses_are_kept(address):
    assert scheduler_address(address).address == address


@pytest.fixture
def closed_port() -> int:
    """A loopback port that nothing listens on (bound, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("timeout_s", [0.3, 1.0])
def test_an_unreachable_scheduler_fails_within_the_timeout(closed_port, timeout_s):
    backend = DaskBackend(scheduler=f"tcp://127.0.0.1:{closed_port}", connect_timeout_s=timeout_s)
    with pytest.raises(RfpSimError, match="cannot reach the Dask scheduler") as err:
        backend.check()
    assert f"tcp://127.0.0.1:{closed_port}" in str(err.value)
    assert "--dask-timeout" in str(err.value)


@pytest.mark.parametrize("timeout", [0, -1.0, float("nan"), float("inf")])
def test_a_bad_connect_timeout_is_refused(timeout):
    with pytest.raises(RfpSimError, match="--dask-timeout"):
        DaskBackend(scheduler="tcp://127.0.0.1:8786", connect_timeout_s=timeout)


@pytest.mark.parametrize("extra, words", [
    (["--dask-timeout", "0.3"], "cannot reach the Dask scheduler"),
    (["--dask-timeout", "0"], "--dask-timeout: must be"),
])
def test_cli_unreachable_scheduler_is_one_line_and_leaves_no_folder(closed_port, extra, words,
                                                                    tmp_path, capsys):
    out = tmp_path / "study"
    code = _cli(["study", "--traj", str(PLAN), "--disturbance", "impulse", "--out", str(out),
                 "--quiet", "--dask-scheduler", f"tcp://127.0.0.1:{closed_port}", *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and words in err[0], err
    assert not out.exists()


def test_cli_dask_timeout_needs_a_scheduler(tmp_path, capsys):
    code = _cli(["study", "--traj", str(PLAN), "--disturbance", "impulse", "--out",
                 str(tmp_path / "o"), "--dask-timeout", "3", "--workers", "2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == ["rfp-sim study: error: --dask-timeout: only with "
                                 "--dask-scheduler"]


def test_cli_dask_timeout_help_states_the_default():
    from rfp_sim.cli import build_parser
    from rfp_sim.study.dask_address import DEFAULT_CONNECT_TIMEOUT_S

    study = build_parser()._subparsers._group_actions[0].choices["study"]  # type: ignore[union-attr]
    option = next(a for a in study._actions if "--dask-timeout" in a.option_strings)
    assert f"default {DEFAULT_CONNECT_TIMEOUT_S:g};" in " ".join(option.help.split())


def _cli(argv: list[str]) -> int:
    try:
        return cli_main(argv)
    except SystemExit as stop:
        return int(stop.code or 0)


class _Future:
    """A finished future whose result raises ``error``."""

    def __init__(self, error: BaseException) -> None:
        self.error = error

    def result(self) -> list[dict]:
        raise self.error


def _killed_worker() -> BaseException:
    from distributed import KilledWorker

    class Worker:
        address = "tcp://10.0.0.7:40000"

    return KilledWorker("run_episode-abc", Worker(), 3)


def _lost() -> BaseException:
    from distributed.client import FutureCancelledError

    return FutureCancelledError("run_episode-abc", "scheduler-connection-lost",
                                "Client lost the connection to the scheduler.")


@pytest.mark.parametrize("error, kind, words", [
    (_lost, ResumableError, "lost the Dask scheduler tcp://127.0.0.1:8786 "
                            "(scheduler-connection-lost); the finished episodes are kept"),
    (_killed_worker, RfpSimError, "episode ge/3/1 was tried on 4 Dask workers"),
    (lambda: ModuleNotFoundError("No module named 'rfp_sim'", name="rfp_sim"), RfpSimError,
     "a Dask worker cannot import rfp_sim"),
])
def test_cluster_failures_of_an_episode_are_one_error(error, kind, words):
    backend = DaskBackend(scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(kind) as err:
        backend._rows(_Future(error()), ["ge/3/1"])
    assert words in str(err.value) and "\n" not in str(err.value)


def test_a_batch_that_kills_its_workers_names_its_episodes():
    backend = DaskBackend(scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(RfpSimError) as err:
        backend._rows(_Future(_killed_worker()), ["ge/3/0", "ge/3/1", "ge/3/2"])
    assert "episodes ge/3/0 to ge/3/2 (3) were tried on 4 Dask workers and each died while " \
           "running them" in str(err.value)


def test_a_lost_scheduler_exits_75_with_one_line(capsys):
    def command() -> int:
        DaskBackend(scheduler="tcp://127.0.0.1:8786")._rows(_Future(_lost()), ["ge/0/0"])
        return 0

    assert guarded("rfp-sim study", command) == ResumableError.exit_code == 75
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("rfp-sim study: error: lost the Dask scheduler")


class _Client:
    def __init__(self, versions: dict[str, str]) -> None:
        self.versions = versions

    def nthreads(self) -> dict[str, int]:
        return dict.fromkeys(self.versions, 1)

    def run(self, function) -> dict[str, str]:
        assert function() is not None  # the function the workers would run works here
        return self.versions


def test_workers_with_another_rfp_sim_are_named():
    import rfp_sim

    backend = DaskBackend(scheduler="tcp://127.0.0.1:8786")
    backend._check_workers(_Client({"tcp://a:1": rfp_sim.__version__}))  # the same: fine
    with pytest.raises(RfpSimError, match=r"Dask worker tcp://b:1 has rfp-sim 0\.0\.1, this "
                                          r"process .*\(1 of 2 workers differ\)"):
        backend._check_workers(_Client({"tcp://a:1": rfp_sim.__version__, "tcp://b:1": "0.0.1"}))
    with pytest.warns(RfpSimWarning, match="has no workers yet"):
        backend._check_workers(_Client({}))


def test_dask_log_levels_are_restored():
    names = ["distributed", "distributed.client", "distributed.scheduler"]
    loggers = [logging.getLogger(n) for n in names]
    before = [lg.level for lg in loggers]
    loggers[1].setLevel(logging.INFO)
    with dask_log_level(logging.CRITICAL + 1):
        assert all(lg.level > logging.CRITICAL for lg in loggers)
        assert not loggers[1].isEnabledFor(logging.ERROR)
    assert loggers[1].level == logging.INFO
    for lg, lv in zip(loggers, before, strict=True):
        lg.setLevel(lv)
