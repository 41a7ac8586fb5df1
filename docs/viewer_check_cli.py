"""The command line shared by ``viewer_check.py`` (web) and ``viewer_check_native.py``:
arguments, the verdict printed, the screenshot written, the exit code."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rfp_sim.errors import RfpSimError
from rfp_sim.recording.expected import read_content
from rfp_sim.recording.viewer_check import Verdict

EXIT_OK, EXIT_NOT_SHOWN, EXIT_BAD_INPUT, EXIT_MISSING_TOOL = 0, 1, 2, 3


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.split(","))
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected WIDTH,HEIGHT, got {text!r}") from e
    if width < 200 or height < 200:
        raise argparse.ArgumentTypeError(f"window {width}x{height} is too small (200x200 min)")
    return width, height


def parse_args(doc: str, default_out: str) -> argparse.Namespace:
    """The arguments; ``content`` the recording's :class:`RecordingContent` and ``at_ns`` the
    time to show [ns] (None: the time the recording opens on). Exits 2 on bad input."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("rrd", type=Path, help="recording to open")
    p.add_argument("--out", type=Path, default=Path(default_out),
                   help=f"screenshot (PNG, default {default_out})")
    p.add_argument("--timeout", type=float, default=300.0, metavar="S",
                   help="give up after S seconds (default 300; the check polls, it does not "
                        "wait out the timeout)")
    p.add_argument("--at", type=float, default=None, metavar="S",
                   help="time cursor of the screenshot [s] (default: where the recording "
                        "opens, the first saturation or the largest push)")
    p.add_argument("--size", type=_size, default=(1600, 1000), metavar="WIDTH,HEIGHT",
                   help="window size (default 1600,1000)")
    args = p.parse_args()
    if not args.rrd.is_file():
        print(f"error: {args.rrd}: no such recording", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)
    if not args.timeout > 0:
        print(f"error: --timeout must be positive, got {args.timeout:g}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)
    try:
        args.content = read_content(args.rrd)
    except RfpSimError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)
    args.at_ns = None if args.at is None else round(1e9 * args.at)
    return args


def finish(verdict: Verdict, out: Path) -> int:
    """Print the verdict, write the screenshot (also of a failed check, to look at), return the
    exit code."""
    if verdict.screenshot is not None:
        out.write_bytes(verdict.screenshot)
        print(f"wrote {out}")
    if verdict.loaded_after_s is not None:
        print(f"loaded after {verdict.loaded_after_s:.0f} s")
    for plot in verdict.plots:
        print(f"  {plot.origin}: " + ("not tested (in a hidden tab, or grey series only)"
                                     if plot.share is None else
                                     f"its series' colours in {plot.share:.0%} of its columns"))
    for problem in verdict.problems:
        print(f"FAIL: {problem}")
    if verdict.ok:
        print("OK: the viewer shows the recording")
    return EXIT_OK if verdict.ok else EXIT_NOT_SHOWN
