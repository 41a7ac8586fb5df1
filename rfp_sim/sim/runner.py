r"""The closed loop: reference → controller → saturation → force at the EE point → MuJoCo step.

Each physics step k (t_k = k·dt) is split dm_control-style around the control computation:

1. ``mj_step1`` — kinematics, M(q) and h(q, v) of the current state (and MuJoCo's qpos/qvel
   checks; MuJoCo's instability counters and a speed bound are checked every
   ``check_every`` steps, and a MuJoCo reset is located by the jump of its clock);
2. every ``control_every`` steps, τ_cmd = controller(q, v, reference(t_k)), clipped into
   ``ctrl`` (held in between);
3. the EE point Jacobian (``mj_jacSite``) and :math:`\tau_{nom} = M(q)\,a_{ref} + h(q, v)`
   (``mj_mulM`` + ``qfrc_bias``) are stored for the margins;
4. the disturbance f(t_k) [N] is applied at the EE site **point** with ``mj_applyFT`` into
   ``qfrc_applied`` (:math:`J_{site}^T f`, not at the body's centre of mass);
5. before-step hooks, ``mj_step2`` (integration), after-step hooks.

The reference is the trajectory's cubic-Hermite sampler (:meth:`Trajectory.sample`), evaluated
for all steps up front, and the disturbance likewise (disturbances depend on time only).
Margins, saturation flags and the planned EE path are computed for all steps after the loop,
in batches. A divergence ends the run early; the log keeps the steps before it.

Reference timing. MuJoCo's semi-implicit Euler updates :math:`v_{k+1} = v_k + \Delta t\,a_k`,
then :math:`q_{k+1} = q_k + \Delta t\,v_{k+1}`: positions live on the grid t_k and velocities,
in effect, half a step earlier (a staggered, leapfrog grid). The controller therefore compares
v_k with :math:`v_{ref}(t_k - \Delta t/2)` (and q_k with q_ref(t_k), using a_ref(t_k)), which
makes the discrete closed loop follow the reference to second order in Δt; comparing with
v_ref(t_k) leaves an error ~ Δt·a·K_d/K_p (3.7 mrad on a planned g_A at 1 ms, 50 rad/s).
The log's ``v_ref`` is the reference at t_k. ``SimConfig.integrator_consistent_reference``
False turns the shift off.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from controllers.base import Controller
from controllers.saturation import TorqueSaturation
from rfp_sim.errors import SimulationError
from rfp_sim.margins import StateMargins, state_margins
from rfp_sim.robot import Robot
from rfp_sim.sim.config import SimConfig
from rfp_sim.sim.divergence import DivergenceMonitor
from rfp_sim.sim.log import SimLog
from rfp_sim.trajectory import Trajectory

#: A hook gets the step index and the live MjData; it may read or change the data.
StepHook = Callable[[int, mujoco.MjData], None]


class ForceSource:
    """Anything with ``force_world(t (K,)) -> (K, 3)`` [N]; see :mod:`rfp_sim.disturbances`."""

    def force_world(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - protocol
        raise NotImplementedError


@dataclass(frozen=True)
class StepHooks:
    """Callables run right before and right after each ``mj_step2``."""

    before_step: Sequence[StepHook] = ()
    after_step: Sequence[StepHook] = ()


def _planned_ee(robot: Robot, q_ref: np.ndarray) -> np.ndarray:
    """FK of each reference row, (K, 3) [m] (own Pinocchio data)."""
    pm = robot.pin_model
    pdata = pm.createData()
    fid = robot.pin_frame_id
    out = np.empty((q_ref.shape[0], 3))
    for k in range(q_ref.shape[0]):
        pin.forwardKinematics(pm, pdata, q_ref[k])
        out[k] = pin.updateFramePlacement(pm, pdata, fid).translation
    return out


def simulate(robot: Robot, trajectory: Trajectory, controller: Controller,
             disturbance: ForceSource | None = None, config: SimConfig | None = None, *,
             hooks: StepHooks | None = None, q0: np.ndarray | None = None,
             v0: np.ndarray | None = None) -> SimLog:
    """Track ``trajectory`` on ``robot``'s MuJoCo model; returns the per-step :class:`SimLog`.

    ``robot`` is the plant (its payload is simulated); the controller carries its own model.
    The initial state defaults to the first node (q_1, v_1).
    """
    config = config or SimConfig()
    trajectory.check_robot(robot)
    model = robot.mj_model
    if abs(model.opt.timestep - config.dt_s) > 1e-15:
        model = mujoco.MjModel.from_xml_string(robot.composed.xml)  # private copy, new dt
        model.opt.timestep = config.dt_s
    n, dt, every = robot.nq, config.dt_s, config.control_every
    steps = config.num_steps(trajectory.duration)
    t = trajectory.t[0] + dt * np.arange(steps)  # (K,)
    q_ref, v_ref, a_ref = trajectory.sample(t)  # (K, n) each
    v_ctrl = v_ref if config.integrator_consistent_reference is False else \
        trajectory.sample(t - 0.5 * dt).v  # (K, n): see "Reference timing" above
    f_ext = np.zeros((steps, 3)) if disturbance is None else \
        np.asarray(disturbance.force_world(t - trajectory.t[0]), dtype=float)
    if f_ext.shape != (steps, 3) or not np.all(np.isfinite(f_ext)):
        raise SimulationError(f"disturbance must give finite (K, 3) forces, got {f_ext.shape}")
    pushing = np.any(f_ext != 0.0, axis=1)  # (K,)

    data = mujoco.MjData(model)
    data.qpos[:] = trajectory.q[0] if q0 is None else q0
    data.qvel[:] = trajectory.v[0] if v0 is None else v0
    act = robot.actuator_ids  # (n,)
    gear = model.actuator_gear[act, 0].copy()  # ctrl = τ / gear
    direct_ctrl = bool(np.array_equal(act, np.arange(n)) and np.all(gear == 1.0))
    saturation = controller.saturation
    controller.reset(dt * every)
    v_max = robot.limits.v_max
    bound = np.where(np.isfinite(v_max), config.runaway_speed_factor * v_max,
                     config.runaway_speed_rad_s)
    monitor = DivergenceMonitor(data, bound)
    hooks = hooks or StepHooks()
    with_margins = config.compute_margins

    clock = np.empty(steps)  # MuJoCo's data.time at each step [s]
    q_log = np.empty((steps, n))
    v_log = np.empty((steps, n))
    tau_cmd = np.empty((steps, n))
    jac = np.zeros((steps, 3, model.nv))
    m_a = np.empty((steps, n))
    bias = np.empty((steps, n))
    ee = np.empty((steps, 3))
    site, body = robot.mj_site_id, int(model.site_bodyid[robot.mj_site_id])
    # hot loop: live MjData views, bound functions, Python lists for per-step flags
    qpos, qvel, qfrc_bias, site_pos = data.qpos, data.qvel, data.qfrc_bias, data.site_xpos[site]
    qfrc, ctrl, zero3 = data.qfrc_applied, data.ctrl, np.zeros(3)
    step1, step2, jac_site, mul_m = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_jacSite, \
        mujoco.mj_mulM
    apply_ft, maximum, minimum = mujoco.mj_applyFT, np.maximum, np.minimum
    command, tau_lo, tau_hi = controller.command, saturation.tau_min, saturation.tau_max
    before, after = tuple(hooks.before_step), tuple(hooks.after_step)
    push_steps, check_every = pushing.tolist(), config.check_every
    clipped = np.empty(n)
    tau = np.zeros(n)
    done, reason, pushed_last = steps, "", False
    for k in range(steps):
        step1(model, data)
        clock[k] = data.time
        q_k, v_k, a_k = q_log[k], v_log[k], a_ref[k]
        q_k[:] = qpos
        v_k[:] = qvel
        if k % every == 0:
            tau = command(q_k, v_k, q_ref[k], v_ctrl[k], a_k)
            if direct_ctrl:  # clip straight into ctrl
                minimum(maximum(tau, tau_lo, out=ctrl), tau_hi, out=ctrl)
            else:
                ctrl[act] = minimum(maximum(tau, tau_lo, out=clipped), tau_hi, out=clipped) / gear
        tau_cmd[k] = tau
        if with_margins:
            jac_site(model, data, jac[k], None, site)
            mul_m(model, data, m_a[k], a_k)
            bias[k] = qfrc_bias
        ee[k] = site_pos
        if push_steps[k]:
            qfrc.fill(0.0)
            apply_ft(model, data, f_ext[k], zero3, site_pos, body, qfrc)
            pushed_last = True
        elif pushed_last:
            qfrc.fill(0.0)
            pushed_last = False
        for hook in before:
            hook(k, data)
        step2(model, data)
        for hook in after:
            hook(k, data)
        if (k + 1) % check_every == 0 or k == steps - 1:
            start = k + 1 - ((k % check_every) + 1)
            if monitor.unstable():  # MuJoCo reset the data: its clock jumped back
                jumped = np.flatnonzero(np.abs(clock[start:k + 1] - dt * np.arange(start, k + 1))
                                        > 0.5 * dt)
                done = start + int(jumped[0]) if jumped.size else k + 1
                reason = monitor.warning() or "MuJoCo instability warning"
                break
            bad = monitor.runaway(v_log[start:k + 1])
            if bad is not None:
                row, reason = bad
                finite = np.all(np.isfinite(v_log[start + row])) and \
                    np.all(np.isfinite(q_log[start + row]))
                done = start + row + (1 if finite else 0)
                break
    if not with_margins:
        m_a[:] = np.nan
        bias[:] = 0.0
    return _assemble(robot, saturation, dt, steps, done, reason, t, q_log, v_log, q_ref, v_ref,
                     a_ref, tau_cmd, m_a + bias, f_ext, ee, jac, with_margins)


def _assemble(robot: Robot, saturation: TorqueSaturation, dt: float, steps: int, done: int,
              reason: str,
              t, q, v, q_ref, v_ref, a_ref, tau_cmd, tau_nom, f_ext, ee, jac,
              with_margins: bool = True) -> SimLog:
    """Truncate to the completed steps and add the batched, derived arrays."""
    s = slice(0, done)
    q, v, tau_cmd, tau_nom, ee, jac = q[s], v[s], tau_cmd[s], tau_nom[s], ee[s], jac[s]
    q_ref, v_ref, a_ref, f_ext = q_ref[s], v_ref[s], a_ref[s], f_ext[s]
    ee_planned = _planned_ee(robot, q_ref)
    if with_margins:
        margins = state_margins(robot, jac[:, :, :robot.nq], tau_nom, f_ext)
    else:
        nan = np.full(done, np.nan)
        margins = StateMargins(nan, nan.copy(), np.zeros(done, dtype=bool))
    return SimLog(
        t=t[s], q=q, v=v, q_ref=q_ref, v_ref=v_ref, a_ref=a_ref, tau_cmd=tau_cmd,
        tau_applied=saturation.clip(tau_cmd), saturated=saturation.flags(tau_cmd),
        tau_nominal=tau_nom, f_ext=f_ext, ee_planned=ee_planned, ee_actual=ee,
        err_joint_rad=np.linalg.norm(q_ref - q, axis=1),
        err_ee_m=np.linalg.norm(ee_planned - ee, axis=1),
        margin_exact_n=margins.margin_exact_n, margin_pinv_n=margins.margin_pinv_n,
        inside_exact=margins.inside_exact, dt_s=dt, steps_planned=steps, steps_completed=done,
        diverged=bool(reason), divergence_reason=reason,
    )
