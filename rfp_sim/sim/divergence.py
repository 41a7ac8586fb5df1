"""Divergence detection: MuJoCo's instability warnings, NaN, and runaway joint speeds.

A runaway speed alone does not make a divergence: the loop then checks the energy balance
(:mod:`rfp_sim.sim.energy`) to tell a numerical blow-up from an arm thrown by its push.

MuJoCo checks qpos/qvel (in ``mj_step1``) and qacc (in ``mj_step2``) for NaN or values beyond
``mjMAXVAL`` and then *resets the data* and counts a warning. :meth:`DivergenceMonitor.warning`
reads those counters (a live view, no copy) after ``mj_step1``. :meth:`runaway` scans a block
of logged speeds at once, which is how the loop keeps the check off its per-step cost.
"""

from __future__ import annotations

import mujoco
import numpy as np

from rfp_sim.sim.shown import shown_pair

_UNSTABLE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
             mujoco.mjtWarning.mjWARN_BADQACC)


class DivergenceMonitor:
    """Watches one ``MjData``; ``speed_bound_rad_s`` (n,) is the runaway threshold."""

    def __init__(self, data: mujoco.MjData, speed_bound_rad_s: np.ndarray) -> None:
        self._counts = data.warning.number  # live view into MjData
        self._start = self._counts.copy()
        self._base = tuple(int(self._start[i]) for i in _UNSTABLE)
        self.speed_bound_rad_s = np.asarray(speed_bound_rad_s, dtype=float)

    @property
    def base(self) -> tuple[int, int, int]:
        """MuJoCo's qpos, qvel and qacc instability counters when the monitor started."""
        return self._base  # type: ignore[return-value]

    def unstable(self) -> bool:
        """Cheap per-step test: did MuJoCo count a qpos, qvel or qacc instability?"""
        c, (i, j, k), (a, b, d) = self._counts, _UNSTABLE, self._base
        return bool(c[i] != a or c[j] != b or c[k] != d)

    def warning(self) -> str | None:
        """A message if MuJoCo flagged the state as unstable since construction."""
        new = np.flatnonzero(self._counts != self._start)
        if new.size == 0:
            return None
        names = [mujoco.mjtWarning(int(i)).name for i in new if int(i) in _UNSTABLE]
        names = names or [mujoco.mjtWarning(int(i)).name for i in new]
        return f"MuJoCo reported {', '.join(names)} (NaN, inf or huge value; state was reset)"

    def runaway(self, v_block: np.ndarray) -> tuple[int, str] | None:
        """First row of ``v_block`` (B, n) [rad/s] that is non-finite or too fast, and why."""
        if (np.abs(v_block) <= self.speed_bound_rad_s).all():  # fast path; NaN compares False
            return None
        bad_value = ~np.isfinite(v_block)
        too_fast = np.abs(np.where(bad_value, 0.0, v_block)) > self.speed_bound_rad_s
        bad = np.any(bad_value | too_fast, axis=1)
        if not np.any(bad):
            return None
        row = int(np.argmax(bad))
        if np.any(bad_value[row]):
            return row, "non-finite joint velocity"
        joint = int(np.argmax(np.abs(v_block[row]) / self.speed_bound_rad_s))
        speed = float(v_block[row, joint])
        shown, bound = shown_pair(abs(speed), float(self.speed_bound_rad_s[joint]))
        return row, (f"runaway joint speed: joint {joint + 1} at {'-' if speed < 0 else ''}"
                     f"{shown} rad/s exceeds {bound} rad/s")
