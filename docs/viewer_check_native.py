"""Open a recording in the native Rerun viewer under Xvfb, check that it shows the data, and
save a screenshot.

The native viewer (``rerun``, rerun-sdk's own CLI) runs in a virtual X display (``xvfb-run``)
on a software Vulkan driver (Mesa's lavapipe); it is driven through its control API
(``rerun.experimental.ViewerClient``) and photographed with its own screenshot call (a grab of
the X root window is black: the Vulkan surface is not composited into it). The check is
:func:`rfp_sim.recording.viewer_check.check`: it waits until the viewer has loaded the file's
time range, moves the time cursor to the moment the recording opens on (``--at`` to choose)
and pauses, waits for the picture to settle and fails if a visible plot is empty.

Debian: ``apt-get install xvfb xauth mesa-vulkan-drivers``.

    python docs/viewer_check_native.py demo.rrd --out demo_native.png

Exit codes: 0 the viewer shows the recording (screenshot written), 1 it does not or the
viewer failed, 2 bad arguments, 3 ``xvfb-run`` or ``rerun`` is missing.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from rerun.experimental import ViewerClient
from viewer_check_cli import EXIT_MISSING_TOOL, finish, parse_args  # beside this script

from rfp_sim.process.interrupts import guarded, install
from rfp_sim.recording.viewer_check import Snapshot, ViewInfo, check


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class NativeViewer:
    """:class:`~rfp_sim.recording.viewer_check.Viewer` over ``ViewerClient``; it cannot list
    the rows it holds (the check then relies on the picture settling)."""

    def __init__(self, url: str) -> None:
        self.url = url
        self._client: ViewerClient | None = None

    @property
    def client(self) -> ViewerClient:
        if self._client is None:
            self._client = ViewerClient(self.url)  # connects: ConnectionError until it listens
        return self._client

    def snapshot(self) -> Snapshot | None:
        try:
            state = self.client.get_state()
        except (ConnectionError, RuntimeError, TimeoutError):
            return None  # still starting
        active = next((r for r in state.recordings if r.store_id == state.active_recording),
                      None)
        timelines = {t.name: None if t.end is None else (t.start or 0, t.end)
                     for t in (active.timelines if active else [])}
        views = tuple(ViewInfo(v.view_id, v.view_class, v.origin, v.visible,
                               tuple(r.summary for r in v.reports if r.severity == "error"))
                      for v in state.views)
        return Snapshot(tuple(s.status for s in state.loading), timelines, views)

    def held_rows(self) -> Mapping[str, int] | None:
        return None

    def set_time(self, timeline: str, time_ns: int) -> None:
        self.client.set_time(timeline, duration=np.timedelta64(time_ns, "ns"),
                             play_state="paused")

    def screenshot(self, view_id: str | None = None) -> bytes | None:
        try:
            return self.client.take_screenshot(view_id)
        except ConnectionError as e:  # the gRPC status NOT_FOUND: the view is not on screen
            if view_id is not None and "NotFound" in str(e):
                return None
            raise


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """Stop ``proc``'s process group (xvfb-run, Xvfb and the viewer)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


def main() -> int:
    args = parse_args(__doc__, default_out="viewer_native.png")
    xvfb, rerun = shutil.which("xvfb-run"), shutil.which("rerun")
    if xvfb is None or rerun is None:
        print("error: needs `xvfb-run` (apt-get install xvfb xauth mesa-vulkan-drivers) and "
              "`rerun` (rerun-sdk) on PATH", file=sys.stderr)
        return EXIT_MISSING_TOOL
    port = _free_port()
    width, height = args.size
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(
            [xvfb, "-a", "-s", f"-screen 0 {width}x{height}x24", rerun, "--port", str(port),
             "--bind", "127.0.0.1", "--window-size", f"{width}x{height}",
             "--hide-welcome-screen", str(args.rrd)],
            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)  # own group
        try:
            viewer = NativeViewer(f"rerun+http://127.0.0.1:{port}/proxy")
            verdict = check(viewer, args.content, timeout_s=args.timeout, at_ns=args.at_ns,
                            progress=print)
        except (OSError, ConnectionError, RuntimeError, TimeoutError) as e:
            log.seek(0)
            tail = log.read().decode(errors="replace").strip().splitlines()[-3:]
            print(f"error: the native viewer failed: {e}", *tail, sep="\n", file=sys.stderr)
            return 1
        finally:
            _stop(proc)
    return finish(verdict, args.out)


if __name__ == "__main__":
    install(Path(__file__).name)  # SIGTERM and Ctrl-C run the clean-up (servers, browser)
    sys.exit(guarded(Path(__file__).name, main))
