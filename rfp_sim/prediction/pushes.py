r"""Push profiles centred on an instant t*: what the bisection scales, and the window it needs.

A profile is a unit-peak shape p(t) with p(t*) = 1; the push of magnitude F along the unit
force direction û is :math:`f(t) = F\,p(t)\,\hat u` [N], f the force of the environment on the
EE (:mod:`rfp_sim.disturbance.profiles`).

- :class:`RampPush` — the quasi-static probe: a raised-cosine ramp over ``rise_s`` that reaches
  F at t*, held for ``hold_s``, then ramped back to zero over ``rise_s``,

  .. math:: p(t) = r\left(\frac{t - t^* + t_r}{t_r}\right)
                   - r\left(\frac{t - t^* - t_h}{t_r}\right), \quad
            r(s) = \tfrac12 - \tfrac12\cos(\pi\,\mathrm{clip}(s, 0, 1))

  (two :class:`~rfp_sim.disturbance.profiles.Step` ramps of opposite sign).
- :class:`ImpulsePush` — the paper's Gaussian impulse centred at t*,
  :math:`p(t) = \exp(-(t - t^*)^2 / w)`, simulated over ±``span`` standard widths √(w/2).

:meth:`~RampPush.shape` is p(t) itself, read off the push of unit magnitude along +x, so the
prediction (:mod:`rfp_sim.prediction.predict`) scales exactly the force the simulator applies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rfp_sim.disturbance.profiles import Disturbance, Impulse, Step
from rfp_sim.errors import RfpSimError

_UNIT_X = np.array([1.0, 0.0, 0.0])


def _shape(push: PushProfile, t_s: np.ndarray, center_s: float) -> np.ndarray:
    """p(t) (K,) at times ``t_s`` [s] of the push of unit peak centred at ``center_s``."""
    times = np.atleast_1d(np.asarray(t_s, dtype=float))
    return push.disturbance(_UNIT_X, 1.0, center_s).force_world(times)[:, 0]


@dataclass(frozen=True)
class RampPush:
    """Raised-cosine ramp of ``rise_s`` [s] up to t*, held ``hold_s`` [s], ramped down."""

    rise_s: float = 0.15
    hold_s: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rise_s) and self.rise_s > 0):
            raise RfpSimError(f"ramp rise time must be a positive number of s, got {self.rise_s}")
        if not (np.isfinite(self.hold_s) and self.hold_s >= 0):
            raise RfpSimError(f"ramp hold time must be >= 0 s, got {self.hold_s}")

    def window(self) -> tuple[float, float]:
        """Seconds before and after t* in which the push is nonzero."""
        return self.rise_s, self.hold_s + self.rise_s

    def disturbance(self, direction: np.ndarray, magnitude_n: float,
                    center_s: float) -> Disturbance:
        """The push of ``magnitude_n`` [N] along ``direction`` peaking at ``center_s`` [s]."""
        up = Step(direction, magnitude_n, onset_s=center_s - self.rise_s, rise_s=self.rise_s)
        down = Step(direction, -magnitude_n, onset_s=center_s + self.hold_s,
                    rise_s=self.rise_s)
        return up + down

    def shape(self, t_s: np.ndarray, center_s: float) -> np.ndarray:
        """The unit-peak profile p(t) (K,) at times ``t_s`` (K,) [s], peak at ``center_s``."""
        return _shape(self, t_s, center_s)


@dataclass(frozen=True)
class ImpulsePush:
    """Gaussian impulse of width ``width_s2`` [s²] (the paper's 0.02) centred at t*."""

    width_s2: float = 0.02
    span: float = 4.0  # simulated half-window, in standard widths √(w/2)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.width_s2) and self.width_s2 > 0):
            raise RfpSimError(f"impulse width must be a positive number of s², "
                              f"got {self.width_s2}")
        if not (np.isfinite(self.span) and self.span > 0):
            raise RfpSimError(f"impulse span must be positive, got {self.span}")

    def window(self) -> tuple[float, float]:
        half = self.span * float(np.sqrt(0.5 * self.width_s2))
        return half, half

    def disturbance(self, direction: np.ndarray, magnitude_n: float,
                    center_s: float) -> Disturbance:
        return Impulse(direction, magnitude_n, center_s, self.width_s2)

    def shape(self, t_s: np.ndarray, center_s: float) -> np.ndarray:
        """The unit-peak profile p(t) (K,) at times ``t_s`` (K,) [s], peak at ``center_s``."""
        return _shape(self, t_s, center_s)


PushProfile = RampPush | ImpulsePush
