"""Open a recording in Rerun's web viewer in headless Chromium and save a screenshot.

A look at a recording before a change lands, without a display or a network: ``rerun
--serve-web`` (rerun-sdk's own CLI) serves the web viewer on a local port, a local HTTP server
serves the .rrd (the viewer's ``?url=`` parameter), headless Chromium (software rendering,
SwiftShader) opens it, and after ``--wait`` seconds the page is captured through the Chrome
DevTools protocol. Console errors of the page are
printed. Optional in CI; needs ``chromium`` (Debian: ``apt-get install chromium``) and the
``websockets`` package (``pip install ".[viewer]"``).

    python docs/viewer_check.py demo.rrd --out demo.png --wait 60

Exit codes: 0 screenshot written, 1 the viewer or the browser failed, 2 bad arguments.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import functools
import http.server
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
from pathlib import Path


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """Terminate ``proc`` and, when it leads its own process group, the group's children."""
    try:
        if os.getpgid(proc.pid) == proc.pid:
            os.killpg(proc.pid, signal.SIGTERM)
        else:
            proc.terminate()
    except ProcessLookupError:
        return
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


def _wait_http(url: str, timeout_s: float) -> object:
    """The decoded body of the first successful GET of ``url`` within ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                return r.read()
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.3)


async def _capture(ws_url: str, wait_s: float, size: tuple[int, int],
                   out: Path) -> list[str]:
    """Wait ``wait_s`` on the open page, save a PNG; return the page's console errors."""
    import websockets

    errors: list[str] = []
    async with websockets.connect(ws_url, max_size=None) as ws:
        ids = iter(range(1, 1_000_000))

        async def call(method: str, **params: object) -> dict:
            msg_id = next(ids)
            await ws.send(json.dumps({"id": msg_id, "method": method, "params": params}))
            while True:
                msg = json.loads(await ws.recv())
                if msg.get("id") == msg_id:
                    return msg.get("result", {})
                _collect(msg, errors)

        await call("Emulation.setDeviceMetricsOverride", width=size[0], height=size[1],
                   deviceScaleFactor=1, mobile=False)
        await call("Runtime.enable")
        await call("Log.enable")
        end = time.monotonic() + wait_s
        while (left := end - time.monotonic()) > 0:
            try:
                _collect(json.loads(await asyncio.wait_for(ws.recv(), left)), errors)
            except TimeoutError:
                break
        shot = await call("Page.captureScreenshot", format="png")
        out.write_bytes(base64.b64decode(shot["data"]))
    return errors


def _collect(msg: dict, errors: list[str]) -> None:
    params = msg.get("params", {})
    if msg.get("method") == "Runtime.consoleAPICalled" and params.get("type") == "error":
        errors.append(" ".join(str(a.get("value", a.get("description", "")))
                               for a in params.get("args", [])))
    elif msg.get("method") == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
        errors.append(params["entry"].get("text", ""))
    elif msg.get("method") == "Runtime.exceptionThrown":
        errors.append(params.get("exceptionDetails", {}).get("text", "exception"))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("rrd", type=Path, help="recording to open")
    p.add_argument("--out", type=Path, default=Path("viewer.png"), help="screenshot (PNG)")
    p.add_argument("--wait", type=float, default=40.0, metavar="S",
                   help="seconds to let the viewer load and render (default 40)")
    p.add_argument("--size", default="1600,1000", help="window WIDTH,HEIGHT (default 1600,1000)")
    p.add_argument("--browser", default=shutil.which("chromium") or "chromium")
    args = p.parse_args()
    if not args.rrd.is_file():
        print(f"error: {args.rrd}: no such recording", file=sys.stderr)
        return 2
    rerun = shutil.which("rerun")
    if rerun is None or shutil.which(args.browser) is None:
        print(f"error: needs `rerun` (rerun-sdk) and a Chromium ({args.browser!r}) on PATH",
              file=sys.stderr)
        return 2
    grpc, web, devtools = _free_port(), _free_port(), _free_port()
    procs = []
    files, rrd_url = _serve_file(args.rrd)
    with tempfile.TemporaryDirectory() as profile:
        try:
            procs.append(subprocess.Popen(  # own process group: the `rerun` script's
                [rerun, "--serve-web", "--port", str(grpc), "--web-viewer-port", str(web),
                 "--bind", "127.0.0.1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True))  # viewer binary is its child, stopped with it
            _wait_http(f"http://127.0.0.1:{web}/", 30.0)
            url = f"http://127.0.0.1:{web}/?url={urllib.parse.quote(rrd_url, safe='')}"
            procs.append(subprocess.Popen(
                [args.browser, "--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--ignore-gpu-blocklist", f"--window-size={args.size}",
                 f"--remote-debugging-port={devtools}", f"--user-data-dir={profile}", url],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            targets = json.loads(_wait_http(f"http://127.0.0.1:{devtools}/json/list", 30.0))
            page = next(t for t in targets if t.get("type") == "page")
            size = tuple(int(v) for v in args.size.split(","))
            errors = asyncio.run(_capture(page["webSocketDebuggerUrl"], args.wait,
                                          (size[0], size[1]), args.out))
        except (OSError, StopIteration, KeyError) as e:
            print(f"error: the viewer check failed: {e}", file=sys.stderr)
            return 1
        finally:
            files.shutdown()
            for proc in reversed(procs):
                _stop(proc)
    for line in dict.fromkeys(e.splitlines()[0] for e in errors if e):  # first lines, once
        print(f"viewer console error: {line}")
    print(f"wrote {args.out} ({len(errors)} console errors)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
