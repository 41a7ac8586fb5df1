r"""External forces on the end-effector point [N], world frame, as functions of time.

Every disturbance maps times t (K,) [s] (measured from the start of the run) to forces
(K, 3). They are **pure**: random ones draw all their parameters when they are made, from an
``np.random.Generator`` passed in, so the same seed gives the same force. ``a + b`` sums them.
A direction is an angle [deg] (the side the push comes *from*, see
:mod:`rfp_sim.disturbance.directions`)
or a vector (the force's own direction).

- :class:`Impulse` — the paper's test force (§7.3, Fig. 9):
  :math:`f(t) = f_{peak}\exp(-(t - t_c)^2 / w)`, f_peak = 350 N, t_c = 0.5 s, w = 0.02 s²;
  impulse :math:`f_{peak}\sqrt{\pi w}` = 87.73 N·s.
- :class:`Constant`, :class:`Step` (raised-cosine ramp of ``rise_s``, optional end).
- :class:`RandomPushes` — half-sine pushes of random direction, peak, onset, duration; pushes
  that overlap in time add up, so |f| can exceed the largest single peak.
- :class:`Noise` — white noise through a 2nd-order Butterworth low-pass of ``cutoff_hz``,
  scaled to the requested standard deviation per axis, linearly interpolated in time.

SciPy's signal module (about a second to import) is imported by the one draw that filters
noise.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rfp_sim.disturbance.directions import force_direction_from_angle, unit_vector
from rfp_sim.errors import RfpSimError

Direction = float | Sequence[float] | np.ndarray


def resolve_direction(direction: Direction) -> np.ndarray:
    """Unit force direction (3,): an angle [deg] about +z, or a 3-vector."""
    if isinstance(direction, int | float) or np.ndim(direction) == 0:
        return force_direction_from_angle(float(np.asarray(direction)), dim=3)
    vec = unit_vector(np.asarray(direction, dtype=float), "force direction")
    if vec.shape != (3,):
        raise RfpSimError(f"force direction must be an angle or a 3-vector, got {vec.tolist()}")
    return vec


class Disturbance(ABC):
    """A force on the EE point: ``force_world(t)`` (K,) → (K, 3) [N]."""

    @abstractmethod
    def force_world(self, t: np.ndarray) -> np.ndarray:
        """Force [N] of the environment on the EE at times ``t`` [s], (K, 3)."""

    def __call__(self, t: float) -> np.ndarray:
        """Force (3,) [N] at one time [s]."""
        return self.force_world(np.array([float(t)]))[0]

    def __add__(self, other: Disturbance) -> Sum:
        return Sum((self, other))


@dataclass(frozen=True)
class Sum(Disturbance):
    """The sum of several disturbances."""

    parts: tuple[Disturbance, ...]

    def force_world(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        total = np.zeros((t.shape[0], 3))
        for part in self.parts:
            total += part.force_world(t)
        return total

    def __add__(self, other: Disturbance) -> Sum:
        return Sum((*self.parts, other))


@dataclass(frozen=True)
class Impulse(Disturbance):
    """Gaussian pulse of peak ``peak_n`` [N] at ``center_s`` [s], width parameter [s²]."""

    direction: Direction = 0.0
    peak_n: float = 350.0
    center_s: float = 0.5
    width_s2: float = 0.02

    def __post_init__(self) -> None:
        if not self.width_s2 > 0:
            raise RfpSimError(f"impulse width must be positive, got {self.width_s2} s²")

    @property
    def impulse_ns(self) -> float:
        """∫ f dt over all time [N·s]."""
        return float(abs(self.peak_n) * np.sqrt(np.pi * self.width_s2))

    def force_world(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        mag = self.peak_n * np.exp(-((t - self.center_s) ** 2) / self.width_s2)  # (K,)
        return mag[:, None] * resolve_direction(self.direction)


@dataclass(frozen=True)
class Constant(Disturbance):
    """A constant force of ``magnitude_n`` [N] along ``direction``."""

    direction: Direction = 0.0
    magnitude_n: float = 0.0

    def force_world(self, t: np.ndarray) -> np.ndarray:
        n = np.asarray(t).shape[0]
        return np.tile(self.magnitude_n * resolve_direction(self.direction), (n, 1))


def _ramp(t: np.ndarray, start_s: float, rise_s: float) -> np.ndarray:
    """0 before ``start_s``, raised cosine up to 1 over ``rise_s``, then 1."""
    if rise_s <= 0:
        return (t >= start_s).astype(float)
    s = np.clip((t - start_s) / rise_s, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * s)


@dataclass(frozen=True)
class Step(Disturbance):
    """``magnitude_n`` [N] from ``onset_s``, ramped in over ``rise_s``, off after ``end_s``."""

    direction: Direction = 0.0
    magnitude_n: float = 0.0
    onset_s: float = 0.0
    rise_s: float = 0.0
    end_s: float = np.inf

    def force_world(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        profile = _ramp(t, self.onset_s, self.rise_s) * (t < self.end_s)  # (K,)
        return (self.magnitude_n * profile)[:, None] * resolve_direction(self.direction)


@dataclass(frozen=True, eq=False)
class RandomPushes(Disturbance):
    r"""Half-sine pushes: onsets (P,) [s], durations (P,) [s], peaks (P,) [N], directions (P, 3).

    .. math:: f(t) = \sum_p \hat f_p \sin(\pi (t - t_p)/d_p)\, u_p
              \quad\text{for } t_p \le t \le t_p + d_p

    Each push p reaches its own peak :math:`\hat f_p`; pushes that overlap in time add as
    vectors, so |f(t)| is at most the sum of the peaks of the pushes active at t.
    """

    onsets_s: np.ndarray
    durations_s: np.ndarray
    peaks_n: np.ndarray
    directions: np.ndarray

    @classmethod
    def draw(cls, rng: np.random.Generator, count: int, *, window_s: tuple[float, float],
             peak_per_push_n: tuple[float, float] = (20.0, 150.0),
             duration_range_s: tuple[float, float] = (0.05, 0.3),
             horizontal: bool = False) -> RandomPushes:
        """``count`` pushes with onsets uniform in ``window_s``, each push's peak uniform in
        ``peak_per_push_n`` [N] and duration in ``duration_range_s`` [s]; directions uniform on
        the sphere (or the horizontal circle). Overlapping pushes add up (see the class)."""
        if count < 0:
            raise RfpSimError(f"push count must be >= 0, got {count}")
        onsets = rng.uniform(*window_s, size=count)
        durations = rng.uniform(*duration_range_s, size=count)
        peaks = rng.uniform(*peak_per_push_n, size=count)
        raw = rng.normal(size=(count, 3))
        if horizontal:
            raw[:, 2] = 0.0
        dirs = raw / np.maximum(np.linalg.norm(raw, axis=1, keepdims=True), 1e-12)
        return cls(onsets, durations, peaks, dirs)

    def force_world(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)[:, None]  # (K, 1)
        phase = (t - self.onsets_s) / self.durations_s  # (K, P)
        active = (phase >= 0.0) & (phase <= 1.0)
        mag = np.where(active, self.peaks_n * np.sin(np.pi * np.clip(phase, 0, 1)), 0.0)
        return mag @ self.directions  # (K, 3)


@functools.lru_cache(maxsize=16)
def _butterworth(cutoff_hz: float, sample_rate_hz: float) -> np.ndarray:
    """Second-order low-pass Butterworth sections, designed once per cutoff and rate (a study
    draws many episodes with the same filter); shared, so callers filter with a copy."""
    from scipy.signal import butter

    return np.asarray(butter(2, cutoff_hz, fs=sample_rate_hz, output="sos"))


@dataclass(frozen=True, eq=False)
class Noise(Disturbance):
    """Band-limited noise sampled at times ``sample_t`` (S,) [s] with values (S, 3) [N]."""

    sample_t: np.ndarray
    samples_n: np.ndarray
    cutoff_hz: float = field(default=0.0)

    @classmethod
    def draw(cls, rng: np.random.Generator, *, std_n: float, cutoff_hz: float, duration_s: float,
             sample_rate_hz: float = 1000.0) -> Noise:
        """Filtered white noise over [0, duration_s], std ``std_n`` [N] per axis."""
        from scipy.signal import sosfilt

        if not (0 < cutoff_hz < sample_rate_hz / 2):
            raise RfpSimError(f"noise cutoff must be in (0, {sample_rate_hz / 2}) Hz, "
                              f"got {cutoff_hz}")
        count = int(np.ceil(duration_s * sample_rate_hz)) + 1
        sos = _butterworth(float(cutoff_hz), float(sample_rate_hz)).copy()
        warm_up = 2000  # samples run through the filter first, then discarded
        white = rng.normal(size=(count + warm_up, 3))
        colored = sosfilt(sos, white, axis=0)[warm_up:]
        colored *= std_n / max(float(colored.std()), 1e-12)
        return cls(np.arange(count) / sample_rate_hz, colored, cutoff_hz)

    def force_world(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        cols = [np.interp(t, self.sample_t, self.samples_n[:, i], left=0.0, right=0.0)
                for i in range(3)]
        return np.stack(cols, axis=1)
