"""Per-step arrays of one closed-loop run while it runs, and their assembly into a SimLog.

:class:`RunBuffers` holds K + 1 rows (row K is the state after the last step) of what the loop
records, the reference and the forces evaluated up front, and the run's cursor (``k`` steps
completed, how it ended). :meth:`RunBuffers.assemble` truncates to the completed steps and
adds the batched, derived arrays: saturation flags, the planned EE path and the margins.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import StateMargins, state_margins
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim.log import SimLog


@dataclass(eq=False)
class RunBuffers:
    """Rows 0..K of one run (K = steps planned); n joints, nv MuJoCo dofs.

    The arrays are views of one arm's rows in the batched loop's (arms, rows, ·) arrays
    (:mod:`rfp_sim.sim.batch`); the reference rows are the same in every run of the arm.
    """

    t: np.ndarray  # (K+1,) [s]
    q_ref: np.ndarray  # (K+1, n) [rad]
    v_ref: np.ndarray  # (K+1, n) [rad/s] reference at t_k (logged)
    v_ctrl: np.ndarray  # (K+1, n) [rad/s] reference the controller sees (half-step shift)
    a_ref: np.ndarray  # (K+1, n) [rad/s²]
    f_ext: np.ndarray  # (K+1, 3) [N] scripted + extra force on the EE point, world frame
    clock: np.ndarray  # (K+1,) MuJoCo's data.time [s]
    q: np.ndarray  # (K+1, n) [rad]
    v: np.ndarray  # (K+1, n) [rad/s]
    tau_cmd: np.ndarray  # (K+1, n) [N·m]
    jac: np.ndarray  # (K+1, 3, nv) EE point Jacobian (zero without margins)
    m_a: np.ndarray  # (K+1, n) [N·m] M(q) a_ref
    bias: np.ndarray  # (K+1, n) [N·m] h(q, v)
    ee: np.ndarray  # (K+1, 3) [m] EE site position
    tau_lo: np.ndarray  # (n,) [N·m]
    tau_hi: np.ndarray  # (n,) [N·m]
    site: int
    with_margins: bool
    k: int = 0  # steps completed
    observed: int = -1  # last row whose step 1 ran
    pushed_last: bool = False  # qfrc_applied holds the last step's push
    reason: str = ""  # why the run diverged ("" if it did not)
    thrown_off: str = ""  # why the run stopped as thrown off its path ("" if it did not)

    @property
    def diverged(self) -> bool:
        return bool(self.reason)

    @property
    def stopped(self) -> bool:
        """The run ended before its planned steps (diverged or thrown off its path)."""
        return bool(self.reason or self.thrown_off)

    def restart(self) -> None:
        """Rewind the cursor for a new run (the arrays are overwritten as it steps)."""
        self.k, self.observed, self.pushed_last, self.reason, self.thrown_off = \
            0, -1, False, "", ""

    def tau_required(self, rows: slice) -> np.ndarray:
        """τ_req = M(q) a_ref + h(q, v) of ``rows`` (K', n) [N·m]; NaN without margins."""
        if not self.with_margins:
            return np.full_like(self.m_a[rows], np.nan)
        return self.m_a[rows] + self.bias[rows]

    def assemble(self, robot: Robot, dt: float, steps_planned: int, ee_planned: np.ndarray,
                 margins: StateMargins | None = None) -> SimLog:
        """The :class:`SimLog` of the ``k`` completed steps; ``ee_planned`` (≥ k, 3) [m] is
        FK of the reference rows, ``margins`` those of the k rows if already computed."""
        done = self.k
        s = slice(0, done)
        q, v, tau_cmd, ee = self.q[s], self.v[s], self.tau_cmd[s], self.ee[s]
        q_ref, v_ref, a_ref, f_ext = (self.q_ref[s].copy(), self.v_ref[s].copy(),
                                      self.a_ref[s].copy(), self.f_ext[s])
        tau_req = self.tau_required(s)
        ee_planned = ee_planned[s].copy()
        if margins is None:
            margins = self.margins(robot)
        lo, hi = self.tau_lo, self.tau_hi
        return SimLog(
            t=self.t[s].copy(), q=q.copy(), v=v.copy(), q_ref=q_ref, v_ref=v_ref, a_ref=a_ref,
            tau_cmd=tau_cmd.copy(), tau_applied=np.minimum(np.maximum(tau_cmd, lo), hi),
            saturated=(tau_cmd < lo) | (tau_cmd > hi),
            tau_required=tau_req, f_ext=f_ext.copy(), ee_planned=ee_planned, ee_actual=ee.copy(),
            err_joint_rad=np.linalg.norm(q_ref - q, axis=1),
            err_ee_m=np.linalg.norm(ee_planned - ee, axis=1),
            margin_exact_n=margins.margin_exact_n, margin_pinv_n=margins.margin_pinv_n,
            inside_exact=margins.inside_exact,
            directional_margin_exact_n=margins.directional_margin_exact_n,
            directional_margin_pinv_n=margins.directional_margin_pinv_n, dt_s=dt,
            steps_planned=steps_planned,
            steps_completed=done, diverged=self.diverged, divergence_reason=self.reason,
            thrown_off_reason=self.thrown_off,
        )


    def margins(self, robot: Robot) -> StateMargins:
        """:func:`~rfp_sim.plan.margins.state_margins` of the k completed rows (undefined
        without margins)."""
        s = slice(0, self.k)
        if not self.with_margins:
            return StateMargins.undefined(self.k)
        return state_margins(robot, self.jac[s][:, :, :robot.nq], self.tau_required(s),
                             self.f_ext[s])


#: planned EE paths by plan, then by (plant, dt, rows) with a weak reference to the plant that
#: made them; a plan's entries leave with it (weakref.finalize), so its id is never reused
_PLANNED_EE: dict[int, dict[tuple[int, float, int], tuple[weakref.ref[Robot], np.ndarray]]] = {}


def planned_ee_of(robot: Robot, trajectory: Trajectory, dt_s: float,
                  q_ref: np.ndarray) -> np.ndarray:
    """:func:`planned_ee` of ``q_ref`` (rows, n), the rows of ``trajectory`` sampled every
    ``dt_s`` [s], computed once per plan, plant, step and row count while the plan lives (a
    recorded or repeated run of a plan needs it each time); read-only."""
    plan_id = id(trajectory)
    paths = _PLANNED_EE.get(plan_id)
    if paths is None:
        paths = _PLANNED_EE[plan_id] = {}
        weakref.finalize(trajectory, _PLANNED_EE.pop, plan_id, None)
    key = (id(robot), float(dt_s), int(q_ref.shape[0]))
    found = paths.get(key)
    if found is not None and found[0]() is robot:
        return found[1]
    path = planned_ee(robot, q_ref)
    path.flags.writeable = False
    paths[key] = (weakref.ref(robot), path)
    return path


def planned_ee(robot: Robot, q_ref: np.ndarray) -> np.ndarray:
    """FK of each reference row, (K, 3) [m] (own Pinocchio data)."""
    pm = robot.pin_model
    pdata = pm.createData()
    fid = robot.pin_frame_id
    out = np.empty((q_ref.shape[0], 3))
    for k in range(q_ref.shape[0]):
        pin.forwardKinematics(pm, pdata, q_ref[k])
        out[k] = pin.updateFramePlacement(pm, pdata, fid).translation
    return out
