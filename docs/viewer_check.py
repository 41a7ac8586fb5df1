"""Open a recording in Rerun's web viewer in headless Chromium, check that it shows the data, and
save a screenshot.

Offline and without a display: ``rerun --serve-web`` (rerun-sdk's own CLI) serves the web
viewer on a local port, a local HTTP server serves the .rrd (the viewer's ``?url=``
parameter), and headless Chromium (software rendering, SwiftShader) opens it. The page is
driven through the Chrome DevTools protocol and the viewer's own JavaScript handle
(``window._handle``, a ``WebHandle``): ``viewer_state()`` says what it loads and shows,
``save_recording()`` what it holds, and ``viewer_control()`` moves the time cursor and
screenshots single views. The check is :func:`rfp_sim.recording.viewer_check.check`: it waits
until the viewer holds every timed row of the file, moves the time cursor to the moment the
recording opens on (``--at`` to choose) and pauses, waits for the picture to settle and fails
if a visible plot is empty. Console errors of the page are printed.

Needs ``chromium`` (Debian: ``apt-get install chromium``) and the ``websockets`` package
(``pip install ".[viewer]"``).

    python docs/viewer_check.py demo.rrd --out demo.png

Exit codes: 0 the viewer shows the recording (screenshot written), 1 it does not or the viewer
or the browser failed, 2 bad arguments, 3 ``chromium``, ``rerun`` or ``websockets`` is
missing.
"""

from __future__ import annotations

import base64
import functools
import http.server
import importlib.util
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import urllib.request
from collections.abc import Mapping
from itertools import count
from pathlib import Path
from typing import TYPE_CHECKING, Any

from viewer_check_cli import EXIT_MISSING_TOOL, finish, parse_args  # beside this script

from rfp_sim.process.interrupts import guarded, install
from rfp_sim.recording.expected import timed_rows
from rfp_sim.recording.viewer_check import Snapshot, ViewInfo, check

if TYPE_CHECKING:
    from websockets.sync.client import ClientConnection

# Field numbers of rerun 0.41's viewer_control.proto (package rerun.viewer_control.v1alpha1),
# the messages the web handle's viewer_state() and viewer_control() exchange.
_STATE_ACTIVE, _STATE_RECORDINGS, _STATE_VIEWS, _STATE_LOADING = 2, 3, 5, 7
_RECORDING_ID, _RECORDING_TIMELINES = 1, 2
_TIMELINE_TIMELINE, _TIMELINE_RANGE = 1, 3  # ViewerTimeline; Timeline.name and TimeRange 1, 2
_VIEW_ID, _VIEW_CLASS, _VIEW_ORIGIN, _VIEW_VISIBLE, _VIEW_REPORTS = 1, 2, 4, 5, 6
_REQUEST_SCREENSHOT, _REQUEST_SET_TIME = 5, 6  # ViewerControlRequest/Response oneof
_SET_TIME_TIMELINE, _SET_TIME_TIME, _SET_TIME_PLAY_STATE, _PLAY_STATE_PAUSED = 2, 3, 5, 1

#: Longest wait for the viewer's answer to one control request (a screenshot needs painted
#: frames, seconds apart with software rendering on a busy machine) [s].
CONTROL_TIMEOUT_S = 120
#: A JavaScript function turning a Uint8Array into base64 (in slices: apply() has an
#: argument limit).
_B64 = ("(b) => { let s = ''; for (let i = 0; i < b.length; i += 8192) "
        "s += String.fromCharCode.apply(null, b.subarray(i, i + 8192)); return btoa(s); }")


# ------------------------------------------------------------------ protobuf wire format
def _varint(buf: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = buf[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def _fields(buf: bytes) -> list[tuple[int, Any]]:
    """The (field number, value) pairs of a protobuf message: ints, or bytes for the
    length-delimited ones (strings, messages)."""
    out: list[tuple[int, Any]] = []
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        wire = key & 7
        value: int | bytes
        if wire == 0:
            value, i = _varint(buf, i)
        elif wire == 2:
            n, i = _varint(buf, i)
            value, i = buf[i:i + n], i + n
        elif wire in (1, 5):
            n = 8 if wire == 1 else 4
            value, i = int.from_bytes(buf[i:i + n], "little"), i + n
        else:
            raise ValueError(f"protobuf wire type {wire} is not supported")
        out.append((key >> 3, value))
    return out


def _get(buf: bytes, field: int, default: Any = None) -> Any:
    return next((v for f, v in _fields(buf) if f == field), default)


def _all(buf: bytes, field: int) -> list[Any]:
    return [v for f, v in _fields(buf) if f == field]


def _encode(field: int, value: bytes | int) -> bytes:
    def varint(n: int) -> bytes:
        out = bytearray()
        while n >= 0x80:
            out.append(n & 0x7F | 0x80)
            n >>= 7
        return bytes([*out, n])

    if isinstance(value, int):
        return varint(field << 3) + varint(value)
    return varint(field << 3 | 2) + varint(len(value)) + value


def snapshot_from_state(state: bytes) -> Snapshot:
    """A GetStateResponse (rerun 0.41) as a :class:`Snapshot` of the active recording."""
    active = _get(state, _STATE_ACTIVE, b"")
    timelines: dict[str, tuple[int, int] | None] = {}
    for recording in _all(state, _STATE_RECORDINGS):
        if _get(recording, _RECORDING_ID, b"") != active:
            continue
        for timeline in _all(recording, _RECORDING_TIMELINES):
            name = _get(_get(timeline, _TIMELINE_TIMELINE, b""), 1, b"").decode()
            span = _get(timeline, _TIMELINE_RANGE)  # absent: no data yet; 0 fields omitted
            timelines[name] = None if span is None else (_get(span, 1, 0), _get(span, 2, 0))
    views = tuple(
        ViewInfo(_get(v, _VIEW_ID, b"").decode(), _get(v, _VIEW_CLASS, b"").decode(),
                 _get(v, _VIEW_ORIGIN, b"").decode(), bool(_get(v, _VIEW_VISIBLE, 0)),
                 tuple(_get(r, 2, b"").decode() for r in _all(v, _VIEW_REPORTS)
                       if _get(r, 1, b"") == b"error"))
        for v in _all(state, _STATE_VIEWS))
    loading = tuple(_get(s, 2, b"").decode() for s in _all(state, _STATE_LOADING))
    return Snapshot(loading, timelines, views)


# ------------------------------------------------------------------ the page
class _Page:
    """A Chrome DevTools connection to one page; console errors collected on the way."""

    def __init__(self, ws: ClientConnection, deadline: float, width: int) -> None:
        self.ws = ws
        self.deadline = deadline
        self.width = width
        self.ids = count(1)
        self.errors: list[str] = []

    def call(self, method: str, **params: object) -> dict:
        msg_id = next(self.ids)
        self.ws.send(json.dumps({"id": msg_id, "method": method, "params": params}))
        while True:  # a busy page answers only between its long tasks: wait to the deadline
            msg = json.loads(self.ws.recv(timeout=max(1.0, self.deadline - time.monotonic())))
            # (websockets raises TimeoutError, which the check takes for "not yet")
            if msg.get("id") == msg_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error'].get('message')}")
                return msg.get("result", {})
            self._collect(msg)

    def evaluate(self, expression: str, *, await_promise: bool = False) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                           awaitPromise=await_promise)
        if "exceptionDetails" in result:
            details = result["exceptionDetails"]
            raise RuntimeError(details.get("exception", {}).get("description")
                               or details.get("text", "exception"))
        return result.get("result", {}).get("value")

    def _collect(self, msg: dict) -> None:
        params, method = msg.get("params", {}), msg.get("method")
        if method == "Runtime.consoleAPICalled" and params.get("type") == "error":
            self.errors.append(" ".join(str(a.get("value", a.get("description", "")))
                                        for a in params.get("args", [])))
        elif method == "Runtime.exceptionThrown":
            self.errors.append(params.get("exceptionDetails", {}).get("text", "exception"))


class WebViewer:
    """:class:`~rfp_sim.recording.viewer_check.Viewer` over the web viewer's JavaScript
    handle."""

    def __init__(self, page: _Page) -> None:
        self.page = page

    def _bytes(self, js: str, *, await_promise: bool = False) -> bytes | None:
        value = self.page.evaluate(js, await_promise=await_promise)
        return None if value is None else base64.b64decode(value)

    def snapshot(self) -> Snapshot | None:
        state = self._bytes(f"window._handle ? ({_B64})(window._handle.viewer_state()) : null")
        return None if state is None else snapshot_from_state(state)

    def held_rows(self) -> Mapping[str, int] | None:
        try:
            rrd = self._bytes(f"({_B64})(window._handle.save_recording())")
        except RuntimeError:  # "No active recording to save" while the first messages land
            return {}
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "held.rrd"
            path.write_bytes(rrd or b"")
            return timed_rows(path)

    def _control(self, request: bytes) -> bytes:
        """One ViewerControlRequest; its response (RuntimeError if the viewer refuses it or
        leaves it unanswered for :data:`CONTROL_TIMEOUT_S`).

        The viewer answers from its frame loop, and a paused viewer paints a frame only on an
        event: until the answer is there, the mouse moves to and fro over the top bar (away
        from every view, so no photographed view shows a hover)."""
        self.page.evaluate(
            f"window.__rfp_answer = null; window._handle.viewer_control(new Uint8Array("
            f"{list(request)})).then(b => {{ window.__rfp_answer = {{ok: ({_B64})(b)}}; }}, "
            f"e => {{ window.__rfp_answer = {{error: String(e)}}; }}); 0")
        end = time.monotonic() + CONTROL_TIMEOUT_S
        step = 0
        while (answer := self.page.evaluate("window.__rfp_answer")) is None:
            if time.monotonic() > end:
                raise RuntimeError(f"the viewer left a request unanswered for "
                                   f"{CONTROL_TIMEOUT_S} s")
            step += 1
            self.page.call("Input.dispatchMouseEvent", type="mouseMoved",
                           x=self.page.width * 0.75 + step % 2, y=8)
            time.sleep(0.2)
        if "error" in answer:
            raise RuntimeError(answer["error"])
        return base64.b64decode(answer["ok"])

    def set_time(self, timeline: str, time_ns: int) -> None:
        self._control(_encode(_REQUEST_SET_TIME,
                              _encode(_SET_TIME_TIMELINE, _encode(1, timeline.encode()))
                              + _encode(_SET_TIME_TIME, _encode(1, time_ns))
                              + _encode(_SET_TIME_PLAY_STATE, _PLAY_STATE_PAUSED)))

    def screenshot(self, view_id: str | None = None) -> bytes | None:
        if view_id is None:
            return base64.b64decode(self.page.call("Page.captureScreenshot",
                                                   format="png")["data"])
        try:
            response = self._control(_encode(_REQUEST_SCREENSHOT, _encode(1, view_id.encode())))
        except RuntimeError as e:  # NOT_FOUND: the view is not on screen (a hidden tab)
            if "NOT_FOUND" in str(e) or "not found" in str(e):
                return None
            raise
        return _get(_get(response, _REQUEST_SCREENSHOT, b""), 1)


# ------------------------------------------------------------------ the servers
def _stop(proc: subprocess.Popen[bytes]) -> None:
    """Terminate ``proc`` and, when it leads its own process group, the group's children."""
    try:
        if os.getpgid(proc.pid) == proc.pid:
            os.killpg(proc.pid, signal.SIGTERM)
        else:
            proc.terminate()
        proc.wait(timeout=10)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _CorsHandler(http.server.SimpleHTTPRequestHandler):
    """Static files with the CORS header the viewer (another local port) needs."""

    def end_headers(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")
        self.send_header("Access-Control-Allow-Headers", "*")
        super().end_headers()

    def do_OPTIONS(self) -> None:
        self.send_response(204)
        self.end_headers()

    def log_message(self, *args: object) -> None:  # quiet
        pass


def _serve_file(path: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    """Serve ``path``'s folder on a free local port; the file's URL."""
    handler = functools.partial(_CorsHandler, directory=str(path.resolve().parent))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    name = urllib.parse.quote(path.name)
    return server, f"http://127.0.0.1:{server.server_address[1]}/{name}"


def _wait_http(url: str, timeout_s: float) -> bytes:
    """The body of the first successful GET of ``url`` within ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                return bytes(r.read())
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.3)


def main() -> int:
    args = parse_args(__doc__, default_out="viewer.png")
    rerun, browser = shutil.which("rerun"), shutil.which("chromium")
    has_websockets = importlib.util.find_spec("websockets") is not None
    if rerun is None or browser is None or not has_websockets:
        print("error: needs `rerun` (rerun-sdk), `chromium` and the websockets package "
              "(pip install \".[viewer]\")", file=sys.stderr)
        return EXIT_MISSING_TOOL
    width, height = args.size
    deadline = time.monotonic() + args.timeout
    grpc, web, devtools = _free_port(), _free_port(), _free_port()
    procs = []
    files, rrd_url = _serve_file(args.rrd)
    page = None
    with tempfile.TemporaryDirectory() as profile:
        try:
            procs.append(subprocess.Popen(  # own process group: the `rerun` script's
                [rerun, "--serve-web", "--port", str(grpc), "--web-viewer-port", str(web),
                 "--bind", "127.0.0.1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True))  # viewer binary is its child, stopped with it
            _wait_http(f"http://127.0.0.1:{web}/", 30.0)
            procs.append(subprocess.Popen(
                [browser, "--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--ignore-gpu-blocklist", f"--window-size={width},{height}",
                 f"--remote-debugging-port={devtools}", f"--user-data-dir={profile}",
                 "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            targets = json.loads(_wait_http(f"http://127.0.0.1:{devtools}/json/list", 30.0))
            target = next(t for t in targets if t.get("type") == "page")
            from websockets.sync.client import connect

            with connect(target["webSocketDebuggerUrl"], max_size=None) as ws:
                page = _Page(ws, deadline, width)
                page.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                          deviceScaleFactor=1, mobile=False)
                page.call("Runtime.enable")
                page.call("Page.navigate", url=f"http://127.0.0.1:{web}/?url="
                                               f"{urllib.parse.quote(rrd_url, safe='')}")
                verdict = check(WebViewer(page), args.content, at_ns=args.at_ns,
                                timeout_s=max(1.0, deadline - time.monotonic()),
                                progress=print)
        except (OSError, StopIteration, KeyError, RuntimeError, TimeoutError) as e:
            print(f"error: the viewer check failed: {e}", file=sys.stderr)
            return 1
        finally:
            files.shutdown()
            for proc in reversed(procs):
                _stop(proc)
    for line in dict.fromkeys(e.splitlines()[0] for e in (page.errors if page else []) if e):
        print(f"viewer console error: {line}")
    return finish(verdict, args.out)


if __name__ == "__main__":
    install(Path(__file__).name)  # SIGTERM and Ctrl-C run the clean-up (servers, browser)
    sys.exit(guarded(Path(__file__).name, main))
