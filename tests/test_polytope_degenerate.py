"""Degenerate and invalid input: a defined result or a clear PolytopeError, never silence."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.errors import PolytopeError
from rfp_sim.polytope import (
    Cone,
    DegeneratePolytopeError,
    HPolytope,
    UnboundedPolytopeError,
    admissible,
    cone_volume,
    force_polytope,
    joint_force_polytope,
    largest_ball,
    largest_ball_lp,
    residual_force_polytope,
)

LO, HI = -10.0 * np.ones(4), 10.0 * np.ones(4)


def test_rank_deficient_jacobian():
    J = np.array([[1.0, 2.0, 0.0, 1.0], [2.0, 4.0, 0.0, 2.0], [0.5, 1.0, 0.0, 0.5]])  # rank 1
    tau = np.array([1.0, 2.0, 0.0, -1.0])
    exact = largest_ball(J, tau, LO, HI, "exact")
    # formula: min over nonzero columns of min(tau - lo, hi - tau) / |J_i|
    norms = np.linalg.norm(J, axis=0)
    expected = min(min(tau[i] + 10, 10 - tau[i]) / norms[i] for i in (0, 1, 3))
    assert exact.radius_n == pytest.approx(expected)
    assert largest_ball_lp(J, tau, LO, HI, "exact").radius_n == pytest.approx(expected)
    polytope = residual_force_polytope(J, tau, LO, HI, "exact")
    with pytest.raises(UnboundedPolytopeError):
        polytope.vertices()
    assert polytope.volume() == np.inf
    # pinv: the zonotope is a segment, so no ball of positive radius fits and its volume is 0
    pinv = largest_ball(J, tau, LO, HI, "pinv")
    assert pinv.radius_n == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(pinv.direction) == pytest.approx(1.0)
    assert residual_force_polytope(J, tau, LO, HI, "pinv").volume() == 0.0
    assert cone_volume(J, tau, LO, HI, Cone.from_vector([1.0, 2.0, 0.5], 20.0), "pinv") == 0.0
    with pytest.raises(DegeneratePolytopeError):
        residual_force_polytope(J, tau, LO, HI, "pinv").vertices()


def test_rank_two_pinv_outside_limits_is_negative():
    J = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])  # rank 2
    tau = np.array([12.0, 0.0, 0.0, 0.0])  # joint 1 beyond its limit by 2 N·m
    # in its plane the flat zonotope is [2, 22] × [-10, 10]: the origin lies 2 N outside
    assert largest_ball(J, tau, LO, HI, "pinv").radius_n == pytest.approx(-2.0)
    assert largest_ball(J, tau, LO, HI, "exact").radius_n == pytest.approx(-2.0)
    # J with a null-space compensation: the pinv set still holds the origin (radius 0)
    J_coupled = np.array([[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    assert largest_ball(J_coupled, tau, LO, HI, "pinv").radius_n == pytest.approx(0.0, abs=1e-12)
    assert largest_ball(J, np.zeros(4), LO, HI, "pinv").radius_n == pytest.approx(0.0, abs=1e-12)


def test_zero_column_is_ignored_unless_violated():
    J = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 2.0, 0.0]])
    tau = np.array([0.0, 0.0, 0.0, 9.0])
    ball = largest_ball(J, tau, LO, HI, "exact")
    assert ball.radius_n == pytest.approx(5.0)  # joint 3: 10 / 2; joint 4 constrains nothing
    np.testing.assert_allclose(np.abs(ball.direction), [0.0, 0.0, 1.0])
    assert largest_ball(J, tau, LO, HI, "pinv").radius_n == pytest.approx(5.0)
    violated = largest_ball(J, np.array([0.0, 0.0, 0.0, 11.0]), LO, HI, "exact")
    assert violated.radius_n == -np.inf and np.all(violated.direction == 0.0)
    assert residual_force_polytope(J, np.array([0.0, 0, 0, 11.0]), LO, HI).is_empty()
    assert largest_ball(np.zeros((3, 4)), None, LO, HI, "exact").radius_n == np.inf


def test_tau_exactly_at_a_limit():
    J = np.random.default_rng(0).uniform(-0.8, 0.8, (3, 4))
    tau = np.array([10.0, 0.0, -3.0, 1.0])
    assert largest_ball(J, tau, LO, HI, "exact").radius_n == 0.0  # joint 1 saturated
    assert largest_ball_lp(J, tau, LO, HI, "exact").radius_n == 0.0
    # pinv may compensate through the null space of J, so only the LP agreement is defined
    assert largest_ball(J, tau, LO, HI, "pinv").radius_n == pytest.approx(
        largest_ball_lp(J, tau, LO, HI, "pinv").radius_n, rel=1e-9)
    # the polytope is still full-dimensional; the cone volume uses the LP fallback
    # f with J_1·f < 0 would need joint 1 beyond τ_max (τ − Jᵀf): that cone meets only the apex
    assert cone_volume(J, tau, LO, HI, Cone.from_vector(-J[:, 0], 30.0)) == 0.0
    assert cone_volume(J, tau, LO, HI, Cone.from_vector(J[:, 0], 30.0)) > 0.0
    assert admissible(J, tau, LO, HI, np.zeros(3))


def test_tau_outside_limits_gives_negative_radius():
    J = np.eye(3, 4)
    tau = np.array([12.0, 0.0, 0.0, 0.0])
    assert largest_ball(J, tau, LO, HI, "exact").radius_n == pytest.approx(-2.0)
    assert largest_ball(J, tau, LO, HI, "pinv").radius_n == pytest.approx(-2.0)
    np.testing.assert_allclose(largest_ball(J, tau, LO, HI).direction, [-1.0, 0.0, 0.0])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_and_inf_are_rejected(bad):
    J = np.eye(3, 4)
    with pytest.raises(PolytopeError, match="J contains NaN or inf"):
        largest_ball(np.where(J == 1.0, bad, J), None, LO, HI)
    with pytest.raises(PolytopeError, match="tau contains"):
        largest_ball(J, np.array([0.0, bad, 0.0, 0.0]), LO, HI)
    with pytest.raises(PolytopeError, match="tau_max contains"):
        force_polytope(J, LO, np.array([1.0, 1.0, bad, 1.0]))
    with pytest.raises(PolytopeError, match="b contains"):
        HPolytope(np.eye(2), np.array([1.0, bad]))


def test_wrong_shapes_and_arguments():
    J = np.eye(3, 4)
    with pytest.raises(PolytopeError, match="tau must have shape"):
        largest_ball(J, np.zeros(3), LO, HI)
    with pytest.raises(PolytopeError, match="tau_min must have shape"):
        largest_ball(J, None, LO[:3], HI)
    with pytest.raises(PolytopeError, match="m = 2 or 3"):
        largest_ball(np.eye(4), None, LO, HI)
    with pytest.raises(PolytopeError, match="J must be"):
        largest_ball(np.zeros(4), None, LO, HI)
    with pytest.raises(PolytopeError, match="tau_min > tau_max at joints \\[2\\]"):  # index 1
        largest_ball(J, None, LO, np.array([10.0, -11.0, 10.0, 10.0]))
    with pytest.raises(PolytopeError, match="valid methods: \\['exact', 'pinv'\\]"):
        largest_ball(J, None, LO, HI, "vertex")
    with pytest.raises(PolytopeError, match="force must have shape"):
        admissible(J, None, LO, HI, np.zeros(2))
    with pytest.raises(PolytopeError, match="takes one Jacobian"):
        residual_force_polytope(np.stack([J, J]), None, LO, HI)
    with pytest.raises(PolytopeError, match="A has 2 rows"):
        HPolytope(np.eye(2), np.ones(3))
    with pytest.raises(PolytopeError, match="half_angle_rad"):
        Cone(np.array([1.0, 0.0, 0.0]), np.pi / 2)
    with pytest.raises(PolytopeError, match="cone axis"):
        Cone.from_vector([0.0, 0.0, 0.0], 10.0)


def test_empty_and_joint_polytopes():
    empty = HPolytope(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]),
                      np.array([1.0, -2.0, 1.0, 1.0]))  # x <= 1 and x >= 2
    assert empty.is_empty() and empty.volume() == 0.0 and empty.vertices().shape == (0, 2)
    flat = HPolytope(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]),
                     np.array([1.0, -1.0, 1.0, 1.0]))  # the segment x = 1
    assert not flat.is_empty() and flat.is_flat() and flat.volume() == 0.0
    joint = joint_force_polytope(np.array([-1.0, -2.0, -3.0]), np.array([1.0, 2.0, 3.0]))
    assert joint.volume() == pytest.approx(48.0)
    faces = joint.faces()
    assert faces.shape == (12, 3)
    vertices = joint.vertices()
    corners = vertices[faces]  # outward orientation: normal points away from the centre
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert np.all(np.einsum("fi,fi->f", normals, corners.mean(axis=1)) > 0.0)
