"""Input checks shared by the polytope modules; every failure is a :class:`PolytopeError`."""

from __future__ import annotations

import numpy as np

from rfp_sim.errors import PolytopeError

TaskJacobian = np.ndarray  # (m, n) or (M, m, n)


def finite_array(value: object, name: str, ndim: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array with one of the allowed ``ndim``; rejects NaN and inf."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise PolytopeError(f"{name} must be a numeric array, got {type(value).__name__}") from e
    if array.ndim not in ndim:
        allowed = " or ".join(f"{d}-D" for d in ndim)
        raise PolytopeError(f"{name} must be {allowed}, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise PolytopeError(f"{name} contains NaN or inf: {array.tolist()}")
    return array


def check_jacobian(J: object) -> np.ndarray:
    """A task Jacobian (m, n) or a batch (M, m, n) with m in {2, 3} and n >= 1."""
    jacobian = finite_array(J, "J", (2, 3))
    m, n = jacobian.shape[-2:]
    if m not in (2, 3):
        raise PolytopeError(f"J must have m = 2 or 3 task-space rows, got shape {jacobian.shape}")
    if n < 1:
        raise PolytopeError(f"J must have at least one joint column, got shape {jacobian.shape}")
    return jacobian


def check_limits(tau_min: object, tau_max: object, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Torque limits (n,) [N·m] with ``tau_min <= tau_max`` element-wise."""
    lower = finite_array(tau_min, "tau_min", (1,))
    upper = finite_array(tau_max, "tau_max", (1,))
    for name, limit in (("tau_min", lower), ("tau_max", upper)):
        if limit.shape != (n,):
            raise PolytopeError(f"{name} must have shape ({n},) to match J, got {limit.shape}")
    bad = np.flatnonzero(lower > upper)
    if bad.size:
        raise PolytopeError(
            f"tau_min > tau_max at joints {(bad + 1).tolist()} (counted from 1): "
            f"{lower[bad].tolist()} > {upper[bad].tolist()}"
        )
    return lower, upper


def check_torque(tau: object, jacobian: np.ndarray) -> np.ndarray:
    """Nominal torque matching ``jacobian``: (n,) for (m, n), (M, n) for (M, m, n); None → 0."""
    expected = (*jacobian.shape[:-2], jacobian.shape[-1])
    if tau is None:
        return np.zeros(expected)
    torque = finite_array(tau, "tau", (1, 2))
    if torque.shape != expected:
        raise PolytopeError(f"tau must have shape {expected} to match J {jacobian.shape}, "
                            f"got {torque.shape}")
    return torque


def check_force(force: object, jacobian: np.ndarray) -> np.ndarray:
    """Force [N] matching ``jacobian``: (m,) for (m, n), (M, m) for (M, m, n)."""
    expected = jacobian.shape[:-1]
    vector = finite_array(force, "force", (1, 2))
    if vector.shape != expected:
        raise PolytopeError(f"force must have shape {expected} to match J {jacobian.shape}, "
                            f"got {vector.shape}")
    return vector


def check_method(method: str, valid: tuple[str, ...]) -> str:
    """``method`` if it is one of ``valid``, else a :class:`PolytopeError` listing them."""
    if method not in valid:
        raise PolytopeError(f"unknown polytope method {method!r}; valid methods: {list(valid)}")
    return method


def check_inputs(J: object, tau: object, tau_min: object,
                 tau_max: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validated ``(J, tau, tau_min, tau_max)``; tau None becomes zeros."""
    jacobian = check_jacobian(J)
    lower, upper = check_limits(tau_min, tau_max, jacobian.shape[-1])
    return jacobian, check_torque(tau, jacobian), lower, upper
