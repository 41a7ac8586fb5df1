"""Per-step arrays of one closed-loop run while it runs, and their assembly into a SimLog.

:class:`RunBuffers` holds K + 1 rows (row K is the state after the last step) of what the loop
records, the reference and the forces evaluated up front, and the loop's cursor (``k`` steps
completed, the held τ_cmd). :meth:`RunBuffers.assemble` truncates to the completed steps and
adds the batched, derived arrays: saturation flags, the planned EE path and the margins.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import StateMargins, state_margins
from rfp_sim.plan.node_times import snap_to_nodes
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim.config import SimConfig
from rfp_sim.sim.controller import TorqueLimits
from rfp_sim.sim.log import SimLog


@dataclass(eq=False)
class RunBuffers:
    """Rows 0..K of one run (K = steps planned); n joints, nv MuJoCo dofs."""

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
    jac: np.ndarray  # (K+1, 3, nv) EE point Jacobian
    m_a: np.ndarray  # (K+1, n) [N·m] M(q) a_ref
    bias: np.ndarray  # (K+1, n) [N·m] h(q, v)
    ee: np.ndarray  # (K+1, 3) [m] EE site position
    act: np.ndarray  # (n,) actuator of each joint
    gear: np.ndarray  # (n,) ctrl = τ / gear
    direct_ctrl: bool  # actuators are joints 0..n-1 with gear 1: clip straight into ctrl
    tau_lo: np.ndarray  # (n,) [N·m]
    tau_hi: np.ndarray  # (n,) [N·m]
    site: int
    body: int
    site_pos: np.ndarray  # (3,) live view of data.site_xpos[site]
    with_margins: bool
    clipped: np.ndarray  # (n,) scratch
    zero3: np.ndarray  # (3,) zero torque for mj_applyFT
    tau: np.ndarray  # (n,) τ_cmd held between control steps [N·m]
    k: int = 0  # steps completed
    observed: int = -1  # last row whose step 1 ran
    pushed_last: bool = False
    reason: str = ""  # why the run diverged ("" if it did not)
    thrown_off: str = ""  # why the run stopped as thrown off its path ("" if it did not)

    @property
    def diverged(self) -> bool:
        return bool(self.reason)

    @property
    def stopped(self) -> bool:
        """The run ended before its planned steps (diverged or thrown off its path)."""
        return bool(self.reason or self.thrown_off)

    @classmethod
    def allocate(cls, robot: Robot, model: mujoco.MjModel, data: mujoco.MjData,
                 trajectory: Trajectory, t: np.ndarray, f_ext: np.ndarray, config: SimConfig,
                 limits: TorqueLimits) -> RunBuffers:
        rows, n, dt = t.shape[0], robot.nq, config.dt_s
        # a step time that is a node up to rounding samples the interval starting there
        q_ref, v_ref, a_ref = trajectory.sample(snap_to_nodes(t, trajectory.t))  # (K+1, n) each
        v_ctrl = v_ref if config.integrator_consistent_reference is False else \
            trajectory.sample(t - 0.5 * dt).v  # see "Reference timing" in rfp_sim.sim.loop
        act = robot.actuator_ids
        gear = model.actuator_gear[act, 0].copy()
        site = robot.mj_site_id
        return cls(
            t=t, q_ref=q_ref, v_ref=v_ref, v_ctrl=v_ctrl, a_ref=a_ref, f_ext=f_ext.copy(),
            clock=np.empty(rows), q=np.empty((rows, n)), v=np.empty((rows, n)),
            tau_cmd=np.empty((rows, n)), jac=np.zeros((rows, 3, model.nv)),
            m_a=np.empty((rows, n)), bias=np.empty((rows, n)), ee=np.empty((rows, 3)),
            act=act, gear=gear,
            direct_ctrl=bool(np.array_equal(act, np.arange(n)) and np.all(gear == 1.0)),
            tau_lo=np.asarray(limits.tau_min, dtype=float),
            tau_hi=np.asarray(limits.tau_max, dtype=float),
            site=site, body=int(model.site_bodyid[site]), site_pos=data.site_xpos[site],
            with_margins=config.compute_margins, clipped=np.empty(n), zero3=np.zeros(3),
            tau=np.zeros(n))

    def tau_required(self, rows: slice) -> np.ndarray:
        """τ_req = M(q) a_ref + h(q, v) of ``rows`` (K', n) [N·m]; NaN without margins."""
        if not self.with_margins:
            return np.full_like(self.m_a[rows], np.nan)
        return self.m_a[rows] + self.bias[rows]

    def assemble(self, robot: Robot, dt: float, steps_planned: int) -> SimLog:
        """The :class:`SimLog` of the ``k`` completed steps."""
        done = self.k
        s = slice(0, done)
        q, v, tau_cmd, ee, jac = self.q[s], self.v[s], self.tau_cmd[s], self.ee[s], self.jac[s]
        q_ref, v_ref, a_ref, f_ext = self.q_ref[s], self.v_ref[s], self.a_ref[s], self.f_ext[s]
        tau_req = self.tau_required(s)
        ee_planned = planned_ee(robot, q_ref)
        if self.with_margins:
            margins = state_margins(robot, jac[:, :, :robot.nq], tau_req, f_ext)
        else:
            margins = StateMargins.undefined(done)
        lo, hi = self.tau_lo, self.tau_hi
        return SimLog(
            t=self.t[s], q=q.copy(), v=v.copy(), q_ref=q_ref, v_ref=v_ref, a_ref=a_ref,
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
