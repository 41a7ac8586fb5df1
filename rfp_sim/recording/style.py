"""Fixed colours, widths and names of the recorded series: the same meaning, the same look.

One hue per quantity in every run and every recording (tab10-based): the margin (ball radius,
worst direction) blue for exact and orange for pinv; the directional margin along f green for
exact and purple for pinv; the planned margins the method's hue as points; |f| and the force
arrow red; the joint error olive, the EE error cyan; the torque limits grey dots. Joints take
the tab10 hues in order. Every plotted series but the limits has a saturated hue (none grey), so
a screenshot tells a curve from the grid (:mod:`rfp_sim.recording.expected`). Legend names are
short (the plot's title says what "ball" and "along f" mean) so that a legend fits the band
beside the data (:data:`rfp_sim.recording.layout.LEGEND_BAND`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SeriesStyle(NamedTuple):
    """Legend name, RGB colour and line width [UI points] of one series."""

    name: str
    color: tuple[int, int, int]
    width: float = 1.5


MARGIN_EXACT = SeriesStyle("ball exact", (31, 119, 180))
MARGIN_PINV = SeriesStyle("ball pinv", (255, 127, 14))
DIRECTIONAL_EXACT = SeriesStyle("along f exact", (44, 160, 44), 2.5)
DIRECTIONAL_PINV = SeriesStyle("along f pinv", (148, 103, 189), 2.5)
PLANNED_EXACT = SeriesStyle("plan ball exact", (31, 119, 180), 5.0)
PLANNED_PINV = SeriesStyle("plan ball pinv", (255, 127, 14), 5.0)
FORCE_NORM = SeriesStyle("|f|", (214, 39, 40), 2.5)
ERR_JOINT = SeriesStyle("‖q_ref − q‖ [rad]", (188, 189, 34))
ERR_EE = SeriesStyle("‖p_ref − p‖ [mm]", (23, 190, 207))
LIMIT = SeriesStyle("limit ±1", (150, 150, 150), 1.5)
SATURATED = SeriesStyle("saturated joints", (214, 39, 40))
LARGEST_PUSH_RGB = (255, 152, 150)  # |f|'s red, lighter: the static arrow of the largest push
PLANNED_PATH_RGB = (44, 160, 44)
ACTUAL_PATH_RGB = (31, 119, 180)
POLYTOPE_RGBA = (120, 180, 255, 45)  # faces: faint, so the arm stays visible
POLYTOPE_EDGE_RGB = (31, 119, 180)

_TAB10 = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
          (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))


def joint_colors(n: int) -> np.ndarray:
    """(n, 3) uint8: joint i gets tab10 hue i (cycled)."""
    return np.array([_TAB10[i % len(_TAB10)] for i in range(n)], dtype=np.uint8)
