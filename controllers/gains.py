r"""PD gains for the joint error dynamics, designed with python-control.

With a perfect model, computed torque leaves n decoupled double integrators in the error
e = q_ref − q (:math:`\ddot e = -u`, u the feedback acceleration). The state feedback
u = K_p e + K_d ė places the poles of

.. math:: \ddot e + K_d \dot e + K_p e = 0 \quad\text{at}\quad
          s = \omega(-\zeta \pm j\sqrt{1-\zeta^2}),

so :math:`K_p = \omega^2` [1/s²] and :math:`K_d = 2\zeta\omega` [1/s] for a bandwidth ω [rad/s]
and damping ratio ζ. ``method="place"`` is Ackermann's formula, which for a chain of
integrators in companion form (:math:`A` the shift, :math:`B = e_n`) reduces to the coefficients
of the desired characteristic polynomial, :math:`K = (a_0, \dots, a_{n-1})` for
:math:`\prod_i (s - p_i) = s^n + a_{n-1}s^{n-1} + \dots + a_0` (exact for the repeated poles
of ζ = 1; ``control.acker`` gives the same K and is the tests' oracle); ``method="lqr"`` solves
the Riccati equation with python-control's ``control.lqr``, with

.. math:: Q = \mathrm{diag}(\omega^4,\; 4\zeta^2\omega^2 - 2\omega^2), \quad R = 1,

whose optimal gain is the same K (needs ζ ≥ 1/√2 for Q ⪰ 0). ``integral=True`` adds the state
∫e and a third pole at −ω (``place`` only): for ζ = 1, :math:`(s + \omega)^3` gives
:math:`K_i = \omega^3, K_p = 3\omega^2, K_d = 3\omega`. Integral action removes the
steady-state error under a sustained force, which computed torque alone leaves at
:math:`e = K_p^{-1} M^{-1} J^T f` — large for light wrist joints. The gains are accelerations per
unit error; :meth:`PDGains.scaled` turns them into N·m/rad for a PD law on torques.
"""

from __future__ import annotations

from types import ModuleType
from typing import NamedTuple

import numpy as np

from rfp_sim.errors import RfpSimError

METHODS = ("place", "lqr")


def _control() -> ModuleType:
    """python-control, imported for an LQR design only: it pulls in scipy.signal and
    matplotlib, about a second of CPU that every process building a default controller (each
    study worker, each Dask worker) would otherwise pay for a closed-form result."""
    import control

    return control


def _placed(poles: np.ndarray) -> np.ndarray:
    """Ackermann's gain (a_0, …, a_{n−1}) of the integrator chain for ``poles`` (n,)."""
    return np.real(np.poly(poles))[:0:-1]


class PDGains(NamedTuple):
    """Per-joint proportional, derivative and (optional) integral gains, each (n,)."""

    kp: np.ndarray  # [1/s²] (computed torque) or [N·m/rad] after scaling
    kd: np.ndarray  # [1/s] or [N·m·s/rad]
    ki: np.ndarray | None = None  # [1/s³] or [N·m/(rad·s)]

    def checked(self, n: int, robot_name: str) -> PDGains:
        """These gains as float arrays, or an error unless kp, kd (and ki) are each (n,)."""
        kp, kd = (np.asarray(g, dtype=float) for g in (self.kp, self.kd))
        if kp.shape != (n,) or kd.shape != (n,):
            raise RfpSimError(f"gains must be ({n},) for {robot_name}, "
                              f"got {kp.shape} and {kd.shape}")
        ki = None if self.ki is None else np.asarray(self.ki, dtype=float)
        if ki is not None and ki.shape != (n,):
            raise RfpSimError(f"integral gains must be ({n},), got {ki.shape}")
        return PDGains(kp, kd, ki)

    def scaled(self, inertia: np.ndarray) -> PDGains:
        """Gains multiplied by a per-joint inertia (n,) [kg·m²], e.g. diag M(q_0)."""
        inertia = np.asarray(inertia, dtype=float)
        ki = None if self.ki is None else self.ki * inertia
        return PDGains(self.kp * inertia, self.kd * inertia, ki)


def design_gains(bandwidth_rad_s: float, damping_ratio: float, n: int,
                 method: str = "place", *, integral: bool = False) -> PDGains:
    """Gains that put each joint's error poles at bandwidth ω [rad/s] and damping ζ."""
    if not (np.isfinite(bandwidth_rad_s) and bandwidth_rad_s > 0):
        raise RfpSimError(f"bandwidth must be a positive number of rad/s, got {bandwidth_rad_s}")
    if not (np.isfinite(damping_ratio) and damping_ratio > 0):
        raise RfpSimError(f"damping ratio must be positive, got {damping_ratio}")
    if n < 1:
        raise RfpSimError(f"number of joints must be >= 1, got {n}")
    w, z = float(bandwidth_rad_s), float(damping_ratio)
    if integral:
        if method != "place":
            raise RfpSimError(f"integral action is designed by 'place' only, not {method!r}")
        return _design_pid(w, z, n)
    if method == "place":
        K = _placed(_pd_poles(w, z))
    elif method == "lqr":
        q_rate = 4 * z * z * w * w - 2 * w * w
        if q_rate < -1e-12:
            raise RfpSimError(f"method 'lqr' needs damping ratio >= 1/sqrt(2), got {z}")
        A = np.array([[0.0, 1.0], [0.0, 0.0]])  # state (e, ė), input −u
        B = np.array([[0.0], [1.0]])
        K, _, _ = _control().lqr(A, B, np.diag([w**4, max(q_rate, 0.0)]), np.eye(1))
        K = np.asarray(K, dtype=float).reshape(-1)
    else:
        raise RfpSimError(f"unknown gain design method {method!r}; valid methods: {list(METHODS)}")
    return PDGains(np.full(n, K[0]), np.full(n, K[1]))


def _pd_poles(w: float, z: float) -> np.ndarray:
    """The two poles ω(−ζ ± √(ζ² − 1)) (complex for ζ < 1)."""
    root = np.sqrt(complex(z * z - 1.0))
    return w * np.array([-z + root, -z - root])


def _design_pid(w: float, z: float, n: int) -> PDGains:
    """Ackermann on the triple integrator (∫e, e, ė): poles of the PD pair and −ω."""
    K = _placed(np.concatenate([_pd_poles(w, z), [-w]]))
    return PDGains(np.full(n, K[1]), np.full(n, K[2]), np.full(n, K[0]))
