"""Check that a running Rerun viewer shows a recording: loaded, complete, plots drawn.

The procedure, for any viewer behind the small :class:`Viewer` interface (the web viewer in
headless Chromium, ``docs/viewer_check.py``; the native viewer under Xvfb,
``docs/viewer_check_native.py``):

1. wait until the viewer loads nothing more and its active recording has the file's timeline
   with the file's time range (:func:`~rfp_sim.recording.expected.read_content`) — a recording
   whose first messages have landed has the timeline without a range, or none;
2. if the viewer can report what it holds, wait until it holds every timed row of the file (the
   viewer takes messages in within its frame loop, so a source that has sent everything is
   not yet a complete store);
3. move the time cursor to ``at_ns`` (default: the time the recording opens on) and pause;
4. take whole-window screenshots, ``poll_s`` apart, until :data:`SETTLED_SHOTS` in a row are
   equal: the picture has settled (the native viewer fetches a file's chunks as it draws, so
   it can be loaded and still paint part of the data);
5. screenshot every time-series view on screen (not in a tab behind another; a view the
   viewer cannot photograph counts as not on screen) and require its series' colours in at least
   :data:`~rfp_sim.recording.expected.MIN_CURVE_SHARE` of its columns; a view that reports an
   error fails too.

Every wait polls until one deadline instead of sleeping a fixed time: how long a viewer takes
depends on the machine and its load, above all with software rendering, where the web viewer
paints no frame while it compiles its shaders and takes in data only between frames.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import NamedTuple, Protocol

from rfp_sim.recording.expected import (
    MIN_CURVE_SHARE,
    RecordingContent,
    curve_share,
    missing_rows,
)

#: Equal whole-window screenshots in a row that count as a settled picture.
SETTLED_SHOTS = 3


class ViewInfo(NamedTuple):
    """One view of the viewer's blueprint; ``errors`` the summaries of its error reports."""

    view_id: str
    kind: str
    origin: str
    visible: bool
    errors: tuple[str, ...] = ()


class Snapshot(NamedTuple):
    """What the viewer shows: sources still loading, the active recording's timelines with
    their [start, end] ranges [ns] (None: no data yet), and the views."""

    loading: tuple[str, ...]
    timelines: Mapping[str, tuple[int, int] | None]
    views: tuple[ViewInfo, ...]


class Viewer(Protocol):
    """The few things the check asks of a running viewer."""

    def snapshot(self) -> Snapshot | None:
        """The current state, None while the viewer itself is still starting."""
        ...

    def held_rows(self) -> Mapping[str, int] | None:
        """Timed rows per entity the viewer holds, None if it cannot tell."""
        ...

    def set_time(self, timeline: str, time_ns: int) -> None:
        """Move the time cursor and pause."""
        ...

    def screenshot(self, view_id: str | None = None) -> bytes | None:
        """A PNG of the whole viewer, or of one view; None if that view is not on screen (a
        view in a tab that is not the active one)."""
        ...


class PlotVerdict(NamedTuple):
    """A time-series view's share of columns in its series' colours; None: not tested (the
    view is not visible, e.g. in another tab, or plots only grey series)."""

    origin: str
    share: float | None


class Verdict(NamedTuple):
    """The outcome: ``problems`` empty means the viewer shows the recording."""

    problems: tuple[str, ...]
    screenshot: bytes | None
    loaded_after_s: float | None
    plots: tuple[PlotVerdict, ...]

    @property
    def ok(self) -> bool:
        return not self.problems


def _describe(snap: Snapshot | None, timeline: str) -> str:
    if snap is None:
        return "the viewer had not started"
    if snap.loading:
        return f"the viewer was still loading ({snap.loading[0]})"
    if timeline not in snap.timelines:
        return f"the recording had no timeline {timeline}"
    return f"the timeline {timeline} spanned {snap.timelines[timeline]} ns"


def _wait(condition: Callable[[], bool], deadline: float, poll_s: float,
          clock: Callable[[], float], sleep: Callable[[float], None]) -> bool:
    """Poll ``condition`` until it holds (True) or the deadline passes (False); a viewer call
    that times out (a page busy past the deadline) counts as not yet."""
    while True:
        try:
            if condition():
                return True
        except TimeoutError:
            pass
        if clock() >= deadline:
            return False
        sleep(poll_s)


def check(viewer: Viewer, content: RecordingContent, *, timeout_s: float,
          at_ns: int | None = None, poll_s: float = 1.0,
          clock: Callable[[], float] = time.monotonic,
          sleep: Callable[[float], None] = time.sleep,
          progress: Callable[[str], None] = lambda message: None) -> Verdict:
    """Run the procedure of the module docstring on ``viewer`` within ``timeout_s``;
    ``progress`` hears each change of the viewer's loading state, with the time."""
    start = clock()
    deadline = start + timeout_s
    timeline, expected_range = content.timeline, content.time_range_ns
    last: list[Snapshot | None] = [None]
    said: list[str] = [""]

    def loaded() -> bool:
        last[0] = snap = viewer.snapshot()
        state = _describe(snap, timeline)
        if state != said[0]:
            said[0] = state
            progress(f"{clock() - start:5.0f} s: {state}")
        return (snap is not None and not snap.loading
                and snap.timelines.get(timeline) == expected_range)

    if not _wait(loaded, deadline, poll_s, clock, sleep):
        return Verdict((f"after {timeout_s:g} s {_describe(last[0], timeline)}, the file "
                        f"spans {expected_range} ns on {timeline}",), None, None, ())
    gaps: list[dict[str, tuple[int, int]]] = [{}]

    def complete() -> bool:
        held = viewer.held_rows()
        gaps[0] = {} if held is None else missing_rows(content, held)
        return not gaps[0]

    if not _wait(complete, deadline, poll_s, clock, sleep):
        listed = ", ".join(f"{e} {h} of {n}" for e, (h, n) in list(gaps[0].items())[:5])
        return Verdict((f"after {timeout_s:g} s the viewer held fewer timed rows than the file "
                        f"for {len(gaps[0])} entities: {listed}",), None, None, ())
    loaded_after = clock() - start
    progress(f"{loaded_after:5.0f} s: the viewer holds every timed row of the file")
    viewer.set_time(timeline, content.opening_ns if at_ns is None else at_ns)
    shots = [viewer.screenshot()]

    def settled() -> bool:
        shots.append(viewer.screenshot())
        last_shots = shots[-SETTLED_SHOTS:]
        return (len(last_shots) == SETTLED_SHOTS and last_shots[0] is not None
                and all(shot == last_shots[0] for shot in last_shots))

    problems = []
    if _wait(settled, deadline, poll_s, clock, sleep):
        progress(f"{clock() - start:5.0f} s: the picture has settled; testing the plots")
    else:
        problems.append(f"the picture had not settled after {timeout_s:g} s")
    snap = viewer.snapshot() or last[0]
    views = {v.origin: v for v in (snap.views if snap else ()) if v.kind == "TimeSeries"}
    plots = []
    for plot in content.plots:
        view = views.get(plot.origin)
        if view is None:
            problems.append(f"the viewer has no time-series view of {plot.origin}")
            continue
        problems += [f"view {plot.origin}: {error}" for error in view.errors]
        png = (viewer.screenshot(view.view_id)
               if plot.shown and view.visible and plot.chromatic() else None)
        if png is None:
            plots.append(PlotVerdict(plot.origin, None))
            continue
        share = curve_share(png, plot.chromatic())
        plots.append(PlotVerdict(plot.origin, share))
        if share < MIN_CURVE_SHARE:
            problems.append(f"view {plot.origin} is empty: its series' colours in {share:.0%} "
                            f"of its columns (a drawn plot: at least {MIN_CURVE_SHARE:.0%})")
    if not any(p.share is not None for p in plots):
        problems.append("no time-series view could be tested")
    return Verdict(tuple(problems), shots[-1], loaded_after, tuple(plots))
