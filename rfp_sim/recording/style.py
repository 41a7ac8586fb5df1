"""Fixed colours, widths and names of the recorded series: the same meaning, the same look.

One hue per quantity in every run and every recording (tab10-based): the margin (ball radius,
worst direction) blue for exact and orange for pinv; the directional margin along f green for
exact and purple for pinv; the planned margins the method's hue as points; |f| and the force
arrow red; the torque limits grey dots. Joints take the tab10 hues in order.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SeriesStyle(NamedTuple):
    """Legend name, RGB colour and line width [UI points] of one series."""

    name: str
    color: tuple[int, int, int]
    width: float = 1.5


MARGIN_EXACT = SeriesStyle("margin exact (ball: worst direction)", (31, 119, 180))
MARGIN_PINV = SeriesStyle("margin pinv (ball)", (255, 127, 14))
DIRECTIONAL_EXACT = SeriesStyle("along f exact (|f| above: outside)", (44, 160, 44), 2.5)
DIRECTIONAL_PINV = SeriesStyle("along f pinv", (148, 103, 189), 2.5)
PLANNED_EXACT = SeriesStyle("planned margin exact", (31, 119, 180), 5.0)
PLANNED_PINV = SeriesStyle("planned margin pinv", (255, 127, 14), 5.0)
FORCE_NORM = SeriesStyle("|f|", (214, 39, 40), 2.5)
ERR_JOINT = SeriesStyle("‖q_ref − q‖ [rad]", (127, 127, 127))
ERR_EE = SeriesStyle("‖p_ref − p‖ [mm]", (23, 190, 207))
LIMIT = SeriesStyle("limit", (150, 150, 150), 1.5)
SATURATED = SeriesStyle("saturated joints", (214, 39, 40))
PLANNED_PATH_RGB = (44, 160, 44)
ACTUAL_PATH_RGB = (31, 119, 180)
POLYTOPE_RGBA = (120, 180, 255, 45)  # faces: faint, so the arm stays visible
POLYTOPE_EDGE_RGB = (31, 119, 180)

_TAB10 = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
          (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))


def joint_colors(n: int) -> np.ndarray:
    """(n, 3) uint8: joint i gets tab10 hue i (cycled)."""
    return np.array([_TAB10[i % len(_TAB10)] for i in range(n)], dtype=np.uint8)
