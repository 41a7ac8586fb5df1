"""The planners' symbolic rows (CasADi) are the numeric rows of rfp_sim.polytope, both methods."""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest

from rfp_sim.polytope import residual_halfspaces
from rfp_sim.polytope.symbolic_rows import ABS_FLOOR, ABS_RTOL, residual_rows


def _unit(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    norms = np.linalg.norm(A, axis=1)
    used = norms > 1e-12
    return A[used] / norms[used, None], b[used] / norms[used], norms[used]


@pytest.mark.parametrize("method", ["exact", "pinv"])
def test_symbolic_rows_equal_numeric_rows(method):
    """Same half-spaces (unit normal, offset) at random J and τ, matched as sets of rows."""
    rng = np.random.default_rng(11)
    n = 6
    tau_max = rng.uniform(20.0, 200.0, n)
    tau_min = -rng.uniform(20.0, 200.0, n)  # asymmetric limits: the mid-point matters
    columns = tuple(range(n))
    J_sym, tau_sym = cs.SX.sym("J", 3, n), cs.SX.sym("tau", n)
    rows = residual_rows(method, J_sym, tau_sym, tau_min, tau_max, columns)
    rows_fn = cs.Function("rows", [J_sym, tau_sym], [rows.A, rows.b])
    for _ in range(5):
        J = rng.normal(size=(3, n))
        tau = rng.uniform(0.8 * tau_min, 0.8 * tau_max)
        A_sym, b_sym = (np.asarray(x) for x in rows_fn(J, tau))
        sym_A, sym_b, sym_norm = _unit(A_sym, b_sym.ravel())
        num_A, num_b, _ = _unit(*residual_halfspaces(J, tau, tau_min, tau_max, method))
        assert len(sym_b) == len(num_b)
        # pinv: |D| smoothed from below by at most ε ≤ δ‖J‖_F max‖J_i × J_j‖ + floor,
        # offsets by Σρ·ε/‖n‖
        eps = ABS_RTOL * np.linalg.norm(J) * max(np.linalg.norm(np.cross(J[:, i], J[:, j]))
                                                for i in range(n) for j in range(n)) + ABS_FLOOR
        slack = np.sum(0.5 * (tau_max - tau_min)) * eps / sym_norm if method == "pinv" \
            else np.zeros_like(sym_b)
        for a, b, gap in zip(sym_A, sym_b, slack, strict=True):
            match = np.argmax(num_A @ a)
            assert num_A[match] @ a == pytest.approx(1.0, abs=1e-12)
            assert num_b[match] - gap - 1e-9 * abs(b) <= b <= num_b[match] + 1e-9 * abs(b)
