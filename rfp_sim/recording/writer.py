"""``write_recording``: one .rrd with every run side by side, written atomically.

Rerun encodes the recording into memory (a ``BinaryStream`` sink, with the blueprint as the
default one, ahead of the data) and the bytes are written by
:func:`rfp_sim.process.files.write_bytes_atomic`, like every other file: the free space is
checked first, a full disk or an unwritable folder is ``cannot write PATH: REASON``, and no
thread of Rerun's ever waits on the disk (its file sink, when the disk fills, can leave the
main thread waiting for a flush that never ends, deaf to signals). Each wait for Rerun is
bounded (:data:`ENCODE_TIMEOUT_S`) and sliced, so Ctrl-C and SIGTERM still end the command.
"""

from __future__ import annotations

import functools
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import rerun as rr
from rerun import ComponentColumn

from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.process.files import OutputError, write_bytes_atomic
from rfp_sim.recording.layout import blueprint, status_text
from rfp_sim.recording.scene3d import log_scene
from rfp_sim.recording.series import log_series
from rfp_sim.sim.log import SimLog


class RunRecord(NamedTuple):
    """One run to record: an entity-path-safe ``name``, its log, (optional) plan, and a short
    ``description`` for its status text (e.g. what the objective is)."""

    name: str
    log: SimLog
    trajectory: Trajectory | None = None
    description: str = ""


@dataclass(frozen=True)
class RecordingOptions:
    """``record_hz`` [Hz]: rate of the 3-D entities (links, EE point, force arrow, admissible
    set; the scalar series keep every step). ``force_scale_m_per_n`` [m/N]: length of 1 N for
    the force arrow and the admissible set (default 0.25 mm per N: 1000 N draws 0.25 m)."""

    record_hz: float = 100.0
    force_scale_m_per_n: float = 2.5e-4

    def __post_init__(self) -> None:
        for name in ("record_hz", "force_scale_m_per_n"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise RfpSimError(f"recording option {name} must be a positive finite number, "
                                  f"got {value!r}")


class StaticFirst:
    """A stream front that logs static data at once and queues everything timed until
    :meth:`replay`: the file then holds the styles, geometry and texts before the first sample,
    so a viewer still loading it already draws them."""

    def __init__(self, stream: rr.RecordingStream) -> None:
        self.stream = stream
        self.queued: list[Callable[[], object]] = []

    def log(self, path: str, entity: rr.AsComponents, *, static: bool = False) -> None:
        if static:
            self.stream.log(path, entity, static=True)
        else:
            self.queued.append(functools.partial(self.stream.log, path, entity))

    def set_time(self, timeline: str, *, duration: float) -> None:
        self.queued.append(functools.partial(self.stream.set_time, timeline, duration=duration))

    def send_columns(self, path: str, *, indexes: list[rr.TimeColumn],
                     columns: Iterable[ComponentColumn]) -> None:
        self.queued.append(functools.partial(self.stream.send_columns, path, indexes=indexes,
                                             columns=columns))

    def replay(self) -> None:
        flush_within(self.stream.flush, ENCODE_TIMEOUT_S)
        for call in self.queued:
            call()
        self.queued.clear()


#: Longest wait for Rerun to encode what was logged [s]. It encodes into memory, so a working
#: encoder never comes near it; only a stuck one reaches it.
ENCODE_TIMEOUT_S = 120.0
#: Each wait for Rerun is cut into slices this long [s]; between them a signal's handler runs.
_WAIT_SLICE_S = 0.2


class EncodeTimeout(RuntimeError):
    """Rerun did not finish encoding within the time allowed."""


def flush_within(flush: Callable[..., object], timeout_s: float) -> None:
    """Call ``flush(timeout_sec=...)`` in slices of :data:`_WAIT_SLICE_S` until it returns;
    :class:`EncodeTimeout` after ``timeout_s``. A signal that arrives meanwhile is handled
    between slices (a single long wait inside Rerun would hold it off)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            flush(timeout_sec=min(_WAIT_SLICE_S, max(deadline - time.monotonic(), 0.0)))
            return
        except RuntimeError as e:
            if "timed out" not in str(e).lower():
                raise
            if time.monotonic() >= deadline:
                raise EncodeTimeout(f"Rerun did not finish encoding within {timeout_s:g} s"
                                    ) from e


def encode_recording(robot: Robot, runs: Sequence[RunRecord], *,
                     options: RecordingOptions = RecordingOptions(),
                     context: Mapping[str, object] | None = None,
                     timeout_s: float = ENCODE_TIMEOUT_S) -> bytes:
    """The .rrd bytes of ``runs``: the default blueprint, the static data, then the timed
    data (see :class:`StaticFirst`)."""
    stream = rr.RecordingStream("rfp-sim")
    scale = options.force_scale_m_per_n
    ends = [float(r.log.t[-1]) for r in runs if len(r.log.t)]
    ends += [float(r.trajectory.t[-1] - r.trajectory.t[0]) for r in runs
             if r.trajectory is not None]  # the node margins' times (series.log_series)
    plan = blueprint([r.name for r in runs], [r.log for r in runs], scale,
                     end_s=max(ends) if ends else None)
    encoded = rr.binary_stream(stream)
    try:
        stream.set_sinks(encoded, default_blueprint=plan)
        front = StaticFirst(stream)
        for name, log, traj, description in runs:
            front.log(f"{name}/status", rr.TextDocument(
                status_text(name, description, log, context or {}, robot),
                media_type=rr.MediaType.MARKDOWN), static=True)
            log_series(front, name, robot, log, traj)
            log_scene(front, f"{name}/world", robot, log, options.record_hz, scale)
        front.replay()
        flush_within(encoded.flush, timeout_s)
        data = encoded.read(flush=False) or b""
    finally:
        stream.disconnect()  # in memory: nothing left to wait for
    return data + (encoded.read(flush=False) or b"")


def write_recording(path: str | os.PathLike[str], robot: Robot, runs: Sequence[RunRecord], *,
                    options: RecordingOptions = RecordingOptions(),
                    context: Mapping[str, object] | None = None) -> Path:
    """Record ``runs`` of ``robot`` into ``path`` (.rrd), atomically; returns the path.

    ``context`` (scenario, push, ...) goes into every run's status text. Any failure to
    write is an :class:`~rfp_sim.process.files.OutputError` naming ``path``.
    """
    try:
        data = encode_recording(robot, runs, options=options, context=context)
    except EncodeTimeout as e:
        raise OutputError(f"cannot write {path}: {e}") from e
    return write_bytes_atomic(path, data)
