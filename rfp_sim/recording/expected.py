"""What a viewer showing a recording must hold and draw, read from the .rrd itself.

:func:`read_content` reads a written .rrd back (``rerun.chunk.RrdReader``): the timeline the
blueprint's time panel names and the time range of the timed data on it, the timed rows per
entity, the time the recording opens on, and for every time-series view of the blueprint the
colours of the series it plots (the static ``SeriesLines`` / ``SeriesPoints`` styles of the
entities under its origin). :func:`missing_rows` compares that with what a viewer holds, and
:func:`curve_share` tells a plot with curves from an empty one in a screenshot of the view: a
curve over the run crosses most columns of the plot in its series' colour, a legend's swatches
only a few (:data:`MIN_CURVE_SHARE`).

Pillow is imported by the screenshot check only.
"""

from __future__ import annotations

import functools
import io
import os
from collections import Counter
from collections.abc import Iterable, Mapping
from typing import NamedTuple

import numpy as np
import pyarrow as pa
from rerun.blueprint.components import ContainerKind
from rerun.chunk import RrdReader

from rfp_sim.errors import RfpSimError
from rfp_sim.recording.layout import WINDOW_BEFORE_S

#: A plot counts as drawn when at least this share of its screenshot's columns holds a pixel of
#: one of its series' colours. Its curves span the run, 1 / (1 + layout.LEGEND_BAND) of the time
#: axis (80 %), less the value axis' labels; a legend's swatches take about 10 px of a 500–1600 px
#: wide plot (1–2 %).
MIN_CURVE_SHARE = 0.4
#: Largest RGB distance from a series' colour at which a pixel counts as that colour (line
#: anti-aliasing and software rasterisers shift the line's core by a few levels).
COLOUR_TOLERANCE = 40.0
#: Smallest chroma (max − min channel) of a colour the image test uses: grey series look like
#: the plot's grid and tick labels, so they cannot tell a curve from an empty plot.
MIN_CHROMA = 60

_STYLE_COLUMNS = ("SeriesLines:colors", "SeriesPoints:colors")


class Plot(NamedTuple):
    """A time-series view of the blueprint: its origin, the RGB colours of its series, and
    whether it is on screen when the recording opens (not in a tab behind another)."""

    origin: str
    colours: tuple[tuple[int, int, int], ...]
    shown: bool = True

    def chromatic(self) -> tuple[tuple[int, int, int], ...]:
        """The colours the image test can use (chroma at least :data:`MIN_CHROMA`)."""
        return tuple(c for c in self.colours if max(c) - min(c) >= MIN_CHROMA)


class RecordingContent(NamedTuple):
    """What a viewer must show of one .rrd (see the module docstring); times in [ns]."""

    timeline: str
    time_range_ns: tuple[int, int]
    timed_rows: dict[str, int]
    opening_ns: int
    plots: tuple[Plot, ...]


def _rgb(packed: int) -> tuple[int, int, int]:
    """Rerun's 0xRRGGBBAA colour as (r, g, b)."""
    return (packed >> 24) & 0xFF, (packed >> 16) & 0xFF, (packed >> 8) & 0xFF


def _last(batch: pa.RecordBatch, column: str) -> list:
    """The last row's values of a column (a list per row; [] for a null row)."""
    return batch.column(column).to_pylist()[-1] or []


def _blueprint_views(reader: RrdReader) -> tuple[str | None, int | None, dict[str, bool]]:
    """The time panel's timeline and time-selection start [ns], and the origins of the
    time-series views with whether each is on screen, from the first blueprint in the file."""
    blueprints = reader.blueprints()
    if not blueprints:
        return None, None, {}
    timeline: str | None = None
    selection_min: int | None = None
    origins: dict[str, str] = {}  # "view/<id>" -> origin
    parents: dict[str, tuple[str, bool]] = {}  # child -> (its container, is it hidden there)
    for chunk in reader.stream(store=blueprints[0]):
        batch = chunk.to_record_batch()
        names = set(batch.schema.names)
        last = functools.partial(_last, batch)
        if "TimePanelBlueprint:timeline" in names:
            timeline = last("TimePanelBlueprint:timeline")[0]
        if "TimePanelBlueprint:time_selection" in names:
            selection = last("TimePanelBlueprint:time_selection")
            selection_min = int(selection[0]["min"]) if selection else None
        if ({"ViewBlueprint:class_identifier", "ViewBlueprint:space_origin"} <= names
                and last("ViewBlueprint:class_identifier")[0] == "TimeSeries"):
            origins[chunk.entity_path.lstrip("/")] = last("ViewBlueprint:space_origin")[0]
        if "ContainerBlueprint:contents" in names:
            tabs = last("ContainerBlueprint:container_kind") == [ContainerKind.Tabs.value]
            active = (last("ContainerBlueprint:active_tab")
                      if "ContainerBlueprint:active_tab" in names else [])
            contents = last("ContainerBlueprint:contents")
            for child in contents:
                hidden = tabs and child != (active[0] if active else contents[0])
                parents[child] = (chunk.entity_path.lstrip("/"), hidden)

    def shown(node: str) -> bool:
        while node in parents:
            node, hidden = parents[node]
            if hidden:
                return False
        return True

    return timeline, selection_min, {origin: shown(view) for view, origin in origins.items()}


def read_content(path: str | os.PathLike[str]) -> RecordingContent:
    """The content of the recording at ``path`` (the first recording store in the file).

    The opening time is where the recording opens on: the blueprint's time-selection start
    plus :data:`~rfp_sim.recording.layout.WINDOW_BEFORE_S` (the moment to review), or the
    timeline's start without a selection. Raises :class:`RfpSimError` if the file has no
    blueprint timeline or no timed data on it.
    """
    try:
        reader = RrdReader(os.fspath(path))
        timeline, selection_min, origins = _blueprint_views(reader)
        colours: dict[str, list[tuple[int, int, int]]] = {}
        t_min, t_max = None, None
        for chunk in reader.stream():
            batch = chunk.to_record_batch()
            if chunk.is_static:
                for name in _STYLE_COLUMNS:
                    if name in batch.schema.names:
                        packed = batch.column(name).to_pylist()[-1] or []
                        colours[chunk.entity_path] = [_rgb(int(c)) for c in packed]
                continue
            if timeline is not None and timeline in batch.schema.names:
                times = np.asarray(batch.column(timeline).cast("int64").to_numpy(
                    zero_copy_only=False))
                if times.size:
                    t_min = int(times.min()) if t_min is None else min(t_min, int(times.min()))
                    t_max = int(times.max()) if t_max is None else max(t_max, int(times.max()))
        rows = timed_rows(path)
    except (OSError, ValueError) as e:
        raise RfpSimError(f"{os.fspath(path)}: not a readable Rerun recording ({e})") from e
    if timeline is None:
        raise RfpSimError(f"{os.fspath(path)}: the blueprint names no timeline")
    if t_min is None or t_max is None:
        raise RfpSimError(f"{os.fspath(path)}: no timed data on the timeline {timeline!r}")
    opening = t_min if selection_min is None else selection_min + round(1e9 * WINDOW_BEFORE_S)
    plots = tuple(Plot(origin, tuple(c for entity, cs in sorted(colours.items())
                                     if entity == origin or entity.startswith(origin + "/")
                                     for c in cs), on_screen)
                  for origin, on_screen in origins.items())
    return RecordingContent(timeline, (t_min, t_max), rows, min(opening, t_max), plots)


def timed_rows(path: str | os.PathLike[str]) -> dict[str, int]:
    """Timed rows per entity of the first recording store of an .rrd file."""
    rows: Counter[str] = Counter()
    for chunk in RrdReader(os.fspath(path)).stream():
        if not chunk.is_static:
            rows[chunk.entity_path] += chunk.to_record_batch().num_rows
    return dict(rows)


def missing_rows(content: RecordingContent, held: Mapping[str, int]) -> dict[str, tuple[int, int]]:
    """Entities of which a viewer holds fewer timed rows than the file: {entity: (held, in
    the file)}."""
    return {entity: (held.get(entity, 0), n) for entity, n in sorted(content.timed_rows.items())
            if held.get(entity, 0) < n}


def curve_share(png: bytes, colours: Iterable[tuple[int, int, int]]) -> float:
    """Share of the image's columns that hold a pixel within :data:`COLOUR_TOLERANCE` of one of
    ``colours`` (0 for no colours)."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)  # (H, W, 3)
    palette = np.asarray(list(colours), dtype=float).reshape(-1, 3)  # (C, 3)
    if not palette.size:
        return 0.0
    near = np.zeros(rgb.shape[:2], dtype=bool)
    for colour in palette:
        near |= np.linalg.norm(rgb - colour, axis=2) <= COLOUR_TOLERANCE
    return float(near.any(axis=0).mean())

