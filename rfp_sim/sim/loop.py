r"""The stepping core: reference → controller → saturation → force at the EE point → MuJoCo step.

:class:`ClosedLoop` owns one MuJoCo ``MjData`` and the per-step arrays of one run.
:func:`rfp_sim.sim.simulate` runs it to the end in one :meth:`ClosedLoop.step` call; the
gymnasium environment and the studies step it a control period at a time with an extra force
at the EE or an extra joint torque. Each physics step k (t_k = t_0 + k·dt) is split
dm_control-style around the control computation:

1. ``mj_step1`` — kinematics, M(q) and h(q, v) of the state at t_k (and MuJoCo's qpos/qvel
   checks); q_k, v_k, the EE point Jacobian (``mj_jacSite``), the EE position and
   :math:`\tau_{req} = M(q)\,a_{ref} + h(q, v)` (``mj_mulM`` + ``qfrc_bias``) are stored;
2. every ``control_every`` steps, τ_cmd = controller(q, v, reference(t_k)) + τ_extra, clipped
   into ``ctrl`` (held in between);
3. f(t_k) = scripted disturbance + f_extra [N] is applied at the EE site **point** with
   ``mj_applyFT`` into ``qfrc_applied`` (:math:`J_{site}^T f`, not at the body's centre of mass);
4. before-step hooks, ``mj_step2`` (integration), after-step hooks; every ``check_every``
   steps MuJoCo's instability counters and a speed bound are checked (a MuJoCo reset is located
   by the jump of its clock).

How a run ends early. *Diverged* (a numerical failure, :attr:`ClosedLoop.diverged`): MuJoCo
rejected the state (NaN, inf or a huge qpos/qvel/qacc, which it resets), a joint speed is not
finite, or a joint exceeds its speed bound (:attr:`SimConfig.runaway_speed_factor` × v_max)
with energy that neither the motors nor the push supplied (:mod:`rfp_sim.sim.energy`). *Thrown
off its path* (an outcome, :attr:`ClosedLoop.thrown_off`): a joint exceeds its speed bound and
the energy balance holds — the push (and the saturated motors) threw the arm; nothing is left
to track, so the run stops there too.

Step 1 of step k + 1 runs at the end of step k, so between :meth:`ClosedLoop.step` calls the
current state's row (:meth:`ClosedLoop.current`) is complete. The reference and the scripted
disturbance (a function of time only) are evaluated for all steps at :meth:`ClosedLoop.reset`;
margins, saturation flags and the planned EE path are computed in batches by
:meth:`ClosedLoop.log`. A run that ends early keeps the steps before the end in its log.

Reference timing. MuJoCo's semi-implicit Euler updates :math:`v_{k+1} = v_k + \Delta t\,a_k`,
then :math:`q_{k+1} = q_k + \Delta t\,v_{k+1}`: positions live on the grid t_k and velocities,
in effect, half a step earlier (a staggered, leapfrog grid). The controller therefore compares
v_k with :math:`v_{ref}(t_k - \Delta t/2)` (and q_k with q_ref(t_k), using a_ref(t_k)), which
makes the discrete closed loop follow the reference to second order in Δt; comparing with
v_ref(t_k) leaves an error of order Δt·a·K_d/K_p.
The log's ``v_ref`` is the reference at t_k. ``SimConfig.integrator_consistent_reference``
False turns the shift off. The reference is the trajectory's sampler
(:meth:`rfp_sim.plan.trajectory.Trajectory.sample`: cubic Hermite for an explicit-Euler plan,
constant acceleration per interval for a trapezoidal one).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from rfp_sim.disturbance.profiles import Disturbance
from rfp_sim.errors import SimulationError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim.buffers import RunBuffers
from rfp_sim.sim.config import SimConfig
from rfp_sim.sim.controller import Controller
from rfp_sim.sim.divergence import DivergenceMonitor
from rfp_sim.sim.energy import energy_balance
from rfp_sim.sim.hooks import StepHooks
from rfp_sim.sim.initial_state import checked_q0, checked_v0
from rfp_sim.sim.log import SimLog

#: Draws one episode's scripted disturbance from a seeded generator.
DisturbanceDraw = Callable[[np.random.Generator], Disturbance | None]


class ClosedLoop:
    """``robot`` (the plant, payload simulated) tracking ``trajectory`` with ``controller``.

    ``disturbance`` is the scripted force on the EE (a function of time since the start), or
    a ``draw(rng) -> Disturbance`` that :meth:`reset` calls with a generator seeded by its
    ``seed`` (random pushes drawn per episode); :attr:`scripted` is the episode's disturbance.
    :meth:`reset` must be called before :meth:`step`.
    """

    def __init__(self, robot: Robot, trajectory: Trajectory, controller: Controller,
                 config: SimConfig | None = None, *,
                 disturbance: Disturbance | DisturbanceDraw | None = None,
                 hooks: StepHooks | None = None) -> None:
        self.robot, self.trajectory, self.controller = robot, trajectory, controller
        self.config = config or SimConfig()
        self.disturbance = disturbance
        self.scripted: Disturbance | None = disturbance if isinstance(disturbance, Disturbance) \
            else None
        self.hooks = hooks or StepHooks()
        trajectory.check_robot(robot)
        model = robot.mj_model
        if abs(model.opt.timestep - self.config.dt_s) > 1e-15:
            model = mujoco.MjModel.from_xml_string(robot.composed.xml)  # private copy, new dt
            model.opt.timestep = self.config.dt_s
        self.model = model
        self.steps_planned = self.config.num_steps(trajectory.duration)
        v_max, cfg = robot.limits.v_max, self.config
        #: (n,) [rad/s]: a joint faster than this ends the run (diverged or thrown off)
        self.speed_bound_rad_s = np.where(np.isfinite(v_max), cfg.runaway_speed_factor * v_max,
                                          cfg.runaway_speed_rad_s)
        self.data = mujoco.MjData(model)
        self._buffers: RunBuffers | None = None

    # ------------------------------------------------------------------ state
    @property
    def k(self) -> int:
        """Physics steps completed since :meth:`reset`."""
        return self._run.k

    @property
    def done(self) -> bool:
        """True once the run reached ``steps_planned``, diverged or was thrown off its path."""
        run = self._run
        return run.stopped or run.k >= self.steps_planned

    @property
    def diverged(self) -> bool:
        return self._run.diverged

    @property
    def divergence_reason(self) -> str:
        return self._run.reason

    @property
    def thrown_off(self) -> bool:
        """The arm was thrown off its path (a physical runaway, not an error)."""
        return bool(self._run.thrown_off)

    @property
    def _run(self) -> RunBuffers:
        if self._buffers is None:
            raise SimulationError("ClosedLoop.reset() must be called before stepping")
        return self._buffers

    def current(self) -> RunBuffers:
        """The run's buffers; row ``k`` is the current state (valid unless diverged)."""
        return self._run

    # ------------------------------------------------------------------ run
    def reset(self, seed: int | None = None, q0: np.ndarray | None = None,
              v0: np.ndarray | None = None) -> None:
        """Start at (q0, v0) (default the first node), at t_0 = the trajectory's start.

        ``seed`` seeds the generator a disturbance ``draw`` gets (None: fresh entropy); the
        loop itself is deterministic, so a fixed disturbance ignores it.
        """
        q_start = self.trajectory.q[0] if q0 is None else checked_q0(self.robot, q0)
        v_start = self.trajectory.v[0] if v0 is None else checked_v0(self.robot, v0)
        if self.disturbance is not None and not isinstance(self.disturbance, Disturbance):
            self.scripted = self.disturbance(np.random.default_rng(seed))
        cfg, traj, steps = self.config, self.trajectory, self.steps_planned
        dt = cfg.dt_s
        t = traj.t[0] + dt * np.arange(steps + 1)  # (K + 1,): row K is the state after the run
        f_ext = np.zeros((steps + 1, 3)) if self.scripted is None else \
            np.asarray(self.scripted.force_world(t - traj.t[0]), dtype=float)
        if f_ext.shape != (steps + 1, 3) or not np.all(np.isfinite(f_ext)):
            raise SimulationError(f"disturbance must give finite (K, 3) forces, got {f_ext.shape}")
        model, data, robot = self.model, self.data, self.robot
        mujoco.mj_resetData(model, data)
        data.qpos[:] = q_start
        data.qvel[:] = v_start
        self.controller.reset(dt * cfg.control_every)
        self._monitor = DivergenceMonitor(data, self.speed_bound_rad_s)
        self._buffers = RunBuffers.allocate(robot, model, data, traj, t, f_ext, cfg,
                                            self.controller.saturation)
        self.step(steps=0)  # step 1 of the initial state

    def step(self, extra_force: np.ndarray | None = None, extra_torque: np.ndarray | None = None,
             steps: int = 1) -> int:
        """Advance up to ``steps`` physics steps; returns how many ran (fewer at the end, on
        divergence or when thrown off its path, 0 once :attr:`done`).

        ``extra_force`` (3,) [N, world] is added to the scripted disturbance on these steps;
        ``extra_torque`` (n,) [N·m] is added to the controller's command before saturation at
        each control step among them (and is part of the logged τ_cmd).
        """
        run = self._run
        k0 = run.k
        k1 = min(k0 + max(int(steps), 0), self.steps_planned)
        if run.stopped:
            return 0
        if extra_force is not None and k1 > k0:
            run.f_ext[k0:k1] += np.asarray(extra_force, dtype=float)
        push_steps = np.any(run.f_ext[k0:k1] != 0.0, axis=1).tolist()
        residual = None if extra_torque is None else np.asarray(extra_torque, dtype=float)
        model, data, every = self.model, self.data, self.config.control_every
        check_every, dt, act, last = self.config.check_every, self.config.dt_s, run.act, \
            self.steps_planned - 1
        # hot loop: live MjData views, bound functions, Python lists for per-step flags
        qpos, qvel, qfrc_bias, site_pos = data.qpos, data.qvel, data.qfrc_bias, run.site_pos
        qfrc, ctrl, zero3, site = data.qfrc_applied, data.ctrl, run.zero3, run.site
        step1, step2, jac_site, mul_m = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_jacSite, \
            mujoco.mj_mulM
        apply_ft, maximum, minimum = mujoco.mj_applyFT, np.maximum, np.minimum
        command = self.controller.command
        tau_lo, tau_hi = run.tau_lo, run.tau_hi
        before, after = tuple(self.hooks.before_step), tuple(self.hooks.after_step)
        q_log, v_log, q_ref, v_ctrl, a_ref = run.q, run.v, run.q_ref, run.v_ctrl, run.a_ref
        tau_cmd, f_ext, clipped, clock = run.tau_cmd, run.f_ext, run.clipped, run.clock
        jac, m_a, bias, ee = run.jac, run.m_a, run.bias, run.ee
        direct_ctrl, body, monitor, with_margins = run.direct_ctrl, run.body, self._monitor, \
            run.with_margins
        tau, pushed_last, observed = run.tau, run.pushed_last, run.observed
        for k in range(k0, k1 + 1):
            if k != observed:  # step 1 of the state at t_k
                step1(model, data)
                clock[k] = data.time
                q_log[k] = qpos
                v_log[k] = qvel
                if with_margins:
                    jac_site(model, data, jac[k], None, site)
                    mul_m(model, data, m_a[k], a_ref[k])
                    bias[k] = qfrc_bias
                ee[k] = site_pos
            if k == k1:
                break
            if k % every == 0:
                tau = command(q_log[k], v_log[k], q_ref[k], v_ctrl[k], a_ref[k])
                if residual is not None:
                    tau = tau + residual
                if direct_ctrl:  # clip straight into ctrl
                    minimum(maximum(tau, tau_lo, out=ctrl), tau_hi, out=ctrl)
                else:
                    ctrl[act] = minimum(maximum(tau, tau_lo, out=clipped), tau_hi,
                                        out=clipped) / run.gear
            tau_cmd[k] = tau
            if push_steps[k - k0]:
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
            if (k + 1) % check_every == 0 or k == last:
                start = k + 1 - ((k % check_every) + 1)
                if monitor.unstable():  # MuJoCo reset the data: its clock jumped back
                    jumped = np.flatnonzero(
                        np.abs(clock[start:k + 1] - dt * np.arange(start, k + 1)) > 0.5 * dt)
                    run.k = start + int(jumped[0]) if jumped.size else k + 1
                    run.reason = monitor.warning() or "MuJoCo instability warning"
                    return run.k - k0
                bad = monitor.runaway(v_log[start:k + 1])
                if bad is not None:
                    self._runaway(start + bad[0], bad[1])
                    return run.k - k0
        run.k, run.tau, run.pushed_last, run.observed = k1, tau, pushed_last, k1
        return k1 - k0

    def _runaway(self, row: int, reason: str) -> None:
        """End the run at ``row``, whose speed is non-finite or beyond the bound: diverged,
        or thrown off its path if the energy balance holds (module docstring)."""
        run = self._run
        finite = bool(np.all(np.isfinite(run.v[row])) and np.all(np.isfinite(run.q[row])))
        run.k = row + (1 if finite else 0)
        if not finite:
            run.reason = reason
            return
        rows = slice(0, row + 1)
        balance = energy_balance(self.model, run.site, run.q[rows], run.v[rows],
                                 np.clip(run.tau_cmd[rows], run.tau_lo, run.tau_hi),
                                 run.f_ext[rows], self.config.dt_s)
        if balance.numerical:
            run.reason = (f"{reason}, with {balance.created_j:.3g} J of energy that neither the "
                          f"initial state, the motors nor the push supplied (energy scale "
                          f"{balance.scale_j:.3g} J)")
        else:
            run.thrown_off = (f"{reason}; its energy is accounted for (the motors and the push "
                              f"supplied {balance.supplied_j:.3g} J)")

    def log(self) -> SimLog:
        """The :class:`SimLog` of the steps completed so far."""
        return self._run.assemble(self.robot, self.config.dt_s, self.steps_planned)
