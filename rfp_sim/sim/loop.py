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

The stepping itself is :class:`~rfp_sim.sim.batch.BatchLoop`'s, K closed loops in lock-step
with (K, ·) arrays; :class:`ClosedLoop` is its one-arm case, so one arm and a batch run the
same code.
"""

from __future__ import annotations

import mujoco
import numpy as np

from rfp_sim.disturbance.profiles import Disturbance
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim.batch import Arm, BatchLoop, DisturbanceDraw
from rfp_sim.sim.buffers import RunBuffers
from rfp_sim.sim.config import SimConfig
from rfp_sim.sim.controller import Controller
from rfp_sim.sim.hooks import StepHooks
from rfp_sim.sim.log import SimLog

__all__ = ["ClosedLoop", "DisturbanceDraw"]


class ClosedLoop:
    """``robot`` (the plant, payload simulated) tracking ``trajectory`` with ``controller``.

    ``disturbance`` is the scripted force on the EE (a function of time since the start), or
    a ``draw(rng) -> Disturbance`` that :meth:`reset` calls with a generator seeded by its
    ``seed`` (random pushes drawn per episode); :attr:`scripted` is the episode's disturbance.
    :meth:`reset` must be called before :meth:`step`. A view of a one-arm
    :class:`~rfp_sim.sim.batch.BatchLoop` (:attr:`batch`), or with :meth:`arm_of` of one
    arm of a larger one.
    """

    def __init__(self, robot: Robot, trajectory: Trajectory, controller: Controller,
                 config: SimConfig | None = None, *,
                 disturbance: Disturbance | DisturbanceDraw | None = None,
                 hooks: StepHooks | None = None) -> None:
        self.robot, self.trajectory, self.controller = robot, trajectory, controller
        self.disturbance = disturbance
        self.hooks = hooks or StepHooks()
        self._bind(BatchLoop([Arm(robot, trajectory, controller, disturbance, self.hooks)],
                             config), 0)

    @classmethod
    def arm_of(cls, batch: BatchLoop, arm: int) -> ClosedLoop:
        """Arm ``arm`` of ``batch`` as a ClosedLoop (its :meth:`step` moves that arm only;
        ``batch.step`` moves them all)."""
        spec = batch.arms[arm]
        loop = cls.__new__(cls)
        loop.robot, loop.trajectory, loop.controller = spec.robot, spec.trajectory, \
            spec.controller
        loop.disturbance, loop.hooks = spec.disturbance, spec.hooks or StepHooks()
        loop._bind(batch, arm)
        return loop

    def _bind(self, batch: BatchLoop, arm: int) -> None:
        self.batch, self.arm = batch, arm
        self.config = self.batch.config
        self.model: mujoco.MjModel = self.batch.models[arm]
        self.data: mujoco.MjData = self.batch.datas[arm]
        self.steps_planned = int(self.batch.steps_planned[arm])
        #: (n,) [rad/s]: a joint faster than this ends the run (diverged or thrown off)
        self.speed_bound_rad_s: np.ndarray = self.batch.speed_bound_rad_s[arm]

    # ------------------------------------------------------------------ state
    @property
    def scripted(self) -> Disturbance | None:
        """The episode's scripted disturbance (drawn at :meth:`reset` for a ``draw``)."""
        return self.batch.scripted[self.arm]

    @property
    def k(self) -> int:
        """Physics steps completed since :meth:`reset`."""
        return self.current().k

    @property
    def done(self) -> bool:
        """True once the run reached ``steps_planned``, diverged or was thrown off its path."""
        run = self.current()
        return run.stopped or run.k >= self.steps_planned

    @property
    def diverged(self) -> bool:
        return self.current().diverged

    @property
    def divergence_reason(self) -> str:
        return self.current().reason

    @property
    def thrown_off(self) -> bool:
        """The arm was thrown off its path (a physical runaway, not an error)."""
        return bool(self.current().thrown_off)

    def current(self) -> RunBuffers:
        """The run's buffers; row ``k`` is the current state (valid unless diverged)."""
        return self.batch.run(self.arm)

    # ------------------------------------------------------------------ run
    def reset(self, seed: int | None = None, q0: np.ndarray | None = None,
              v0: np.ndarray | None = None) -> None:
        """Start at (q0, v0) (default the first node), at t_0 = the trajectory's start.

        ``seed`` seeds the generator a disturbance ``draw`` gets (None: fresh entropy); the
        loop itself is deterministic, so a fixed disturbance ignores it.
        """
        self.batch.reset_arm(self.arm, seed, q0, v0)

    def step(self, extra_force: np.ndarray | None = None, extra_torque: np.ndarray | None = None,
             steps: int = 1) -> int:
        """Advance up to ``steps`` physics steps; returns how many ran (fewer at the end, on
        divergence or when thrown off its path, 0 once :attr:`done`).

        ``extra_force`` (3,) [N, world] is added to the scripted disturbance on these steps;
        ``extra_torque`` (n,) [N·m] is added to the controller's command before saturation at
        each control step among them (and is part of the logged τ_cmd).
        """
        batch, arm = self.batch, self.arm
        if batch.num_arms == 1:
            force = None if extra_force is None else np.asarray(extra_force, dtype=float)[None]
            torque = None if extra_torque is None else \
                np.asarray(extra_torque, dtype=float)[None]
            return int(batch.step(steps, force, torque)[0])
        big = batch.num_arms
        force = torque = None
        if extra_force is not None:
            force = np.zeros((big, 3))
            force[arm] = extra_force
        if extra_torque is not None:
            torque = np.zeros((big, batch.n))
            torque[arm] = extra_torque
        return int(batch.step(steps, force, torque, arms=np.arange(big) == arm)[arm])

    def log(self) -> SimLog:
        """The :class:`SimLog` of the steps completed so far."""
        return self.batch.log(self.arm)
