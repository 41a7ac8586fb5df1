r"""K closed loops stepped in lock-step: the stepping core of every simulation.

:class:`BatchLoop` steps K arms — each its own plant, plan, controller, scripted disturbance
and hooks, all with one :class:`~rfp_sim.sim.config.SimConfig` — through the physics step of
:mod:`rfp_sim.sim.loop` (whose module docstring is the specification: step 1, control,
push, step 2, hooks, divergence and thrown-off detection). One arm is the case K = 1:
:class:`~rfp_sim.sim.loop.ClosedLoop` is a view of a one-arm :class:`BatchLoop`.

What is vectorised over the arms. Each physics step keeps one ``mj_step1`` and one
``mj_step2`` per arm (and the RNEA of each arm's controller, the hooks, with margins
``mj_jacSite`` and ``mj_mulM``, and for a pushed arm ``mju_mulMatTVec``, which writes the push
:math:`J_{site}(q_k)^T f_k` — the generalised force ``mj_applyFT`` computes for a force at the
site point — into ``qfrc_applied``); everything between those calls works on (K, ·) arrays:

- each arm's MuJoCo calls write its current row straight into row i of one (K, W) buffer
  (:class:`_Layout`: [t, q, v] with one ``mj_getState``, EE position, M(q) a_ref, h(q, v), J,
  and τ_cmd from its controller), through views made once (MjData arrays are persistent);
  one assignment per step then stores the K rows in the (K, rows, W) log, and one loads
  the K rows [q_ref, v_ctrl, a_ref, f_ext] the next step reads;
- the controllers' arithmetic on (K, n) (:class:`~rfp_sim.sim.controller.ArmControllers`;
  a controller whose model is the plant may take the inverse dynamics from the plant's own
  step 1, :mod:`rfp_sim.sim.plant_dynamics`), the extra torques, the saturation
  :math:`\min(\max(\tau, \tau_{min}), \tau_{max})` (one arm with direct actuators clips
  straight into ``ctrl``);
- the speed bound check over a block of rows of all arms at one row at once, and at
  :meth:`logs` the margins of all arms' rows in one :func:`~rfp_sim.plan.margins.state_margins`
  call.

Elementwise operations round each entry the same whatever the number of rows, so an arm gives
the same numbers stepped alone or among others. Arms end on their own (their plan's end, a
divergence, thrown off its path) and keep their logs; the others go on. :meth:`step` may move
a subset of the arms (``arms``), and :meth:`reset_arm` restarts one, so arms can be at
different steps (a vector environment's autoreset); rows are then stored by fancy indexing,
and each control step and check falls on the arms whose row is due.
All arms need the same number of joints n, with nq = nv = n.

Compiled. Where the package was built with a C compiler and every arm runs
:class:`~rfp_sim.controllers.ComputedTorque` on its plant's own dynamics without hooks, each
segment of physics steps runs in :mod:`rfp_sim.sim.kernel` instead (:attr:`BatchLoop.compiled`):
the same MuJoCo calls and arithmetic on the same buffers, per arm; the checks that find
something hand back to :meth:`_check` here. ``RFP_SIM_KERNEL=0`` keeps the Python loop, the
reference the tests compare it with.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from rfp_sim.disturbance.profiles import Disturbance
from rfp_sim.errors import SimulationError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import StateMargins, state_margins
from rfp_sim.plan.node_times import snap_to_nodes
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim.arm_controllers import arm_controllers
from rfp_sim.sim.buffers import RunBuffers, planned_ee_of
from rfp_sim.sim.config import SimConfig
from rfp_sim.sim.controller import Controller
from rfp_sim.sim.divergence import DivergenceMonitor
from rfp_sim.sim.energy import energy_balance
from rfp_sim.sim.hooks import StepHook, StepHooks
from rfp_sim.sim.initial_state import checked_q0, checked_v0
from rfp_sim.sim.kernel import (
    MAX_ARMS,
    MAX_JOINTS,
    MAX_PERIOD,
    STEPS_PER_CALL,
    ArmArrays,
    CompiledLaw,
    Kernel,
)
from rfp_sim.sim.kernel import enabled as kernel_enabled
from rfp_sim.sim.log import SimLog
from rfp_sim.sim.plant_dynamics import PlantDynamics, rigid_body_plant

#: Draws one episode's scripted disturbance from a seeded generator.
DisturbanceDraw = Callable[[np.random.Generator], Disturbance | None]

_STATE_SPEC = int(mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS
                  | mujoco.mjtState.mjSTATE_QVEL)  # [t, q (nq), v (nv)]


@dataclass(frozen=True, eq=False)
class Arm:
    """One closed loop of a batch: ``robot`` (the plant, payload simulated) tracking
    ``trajectory`` with ``controller``; ``disturbance`` is the scripted force on the EE (a
    function of time since the start) or a ``draw(rng)`` called at each reset with a generator
    seeded by the reset's seed; ``hooks`` run around each of its ``mj_step2``."""

    robot: Robot
    trajectory: Trajectory
    controller: Controller
    disturbance: Disturbance | DisturbanceDraw | None = None
    hooks: StepHooks | None = None


def _sim_model(robot: Robot, dt_s: float) -> mujoco.MjModel:
    """The robot's MuJoCo model, or a private copy with timestep ``dt_s`` [s]."""
    model = robot.mj_model
    if abs(model.opt.timestep - dt_s) > 1e-15:
        model = mujoco.MjModel.from_xml_string(robot.composed.xml)
        model.opt.timestep = dt_s
    return model


class _Layout(NamedTuple):
    """Columns of one row of the output log for n joints: ``[t, q, v]`` (what
    ``mj_getState`` writes), the EE position, M(q) a_ref, h(q, v), J (3 × n, row-major as
    ``mj_jacSite`` writes it) and τ_cmd."""

    n: int

    @property
    def ee(self) -> slice:
        return slice(1 + 2 * self.n, 4 + 2 * self.n)

    @property
    def m_a(self) -> slice:
        return slice(4 + 2 * self.n, 4 + 3 * self.n)

    @property
    def bias(self) -> slice:
        return slice(4 + 3 * self.n, 4 + 4 * self.n)

    @property
    def jac(self) -> slice:
        return slice(4 + 4 * self.n, 4 + 7 * self.n)

    @property
    def tau(self) -> slice:
        return slice(4 + 7 * self.n, 4 + 8 * self.n)

    @property
    def width(self) -> int:
        return 4 + 8 * self.n


class BatchBuffers(NamedTuple):
    """Every arm's rows at once: (K, rows, ·) views of the batch's logs, arm i's rows 0..its
    planned steps being its :class:`~rfp_sim.sim.buffers.RunBuffers` (rows beyond them are
    unused); for code that reads the same rows of many arms in one operation (a vector
    environment's observations), and what each arm's own views are cut from."""

    t: np.ndarray  # (K, rows) [s]
    q_ref: np.ndarray  # (K, rows, n) [rad]
    v_ref: np.ndarray  # (K, rows, n) [rad/s]
    v_ctrl: np.ndarray  # (K, rows, n) [rad/s] the reference the controller sees
    a_ref: np.ndarray  # (K, rows, n) [rad/s²]
    f_ext: np.ndarray  # (K, rows, 3) [N] world
    clock: np.ndarray  # (K, rows) [s] MuJoCo's data.time
    q: np.ndarray  # (K, rows, n) [rad]
    v: np.ndarray  # (K, rows, n) [rad/s]
    tau_cmd: np.ndarray  # (K, rows, n) [N·m]
    jac: np.ndarray  # (K, rows, 3, n) EE point Jacobian
    m_a: np.ndarray  # (K, rows, n) [N·m] M(q) a_ref
    bias: np.ndarray  # (K, rows, n) [N·m] h(q, v)
    ee: np.ndarray  # (K, rows, 3) [m] EE site position
    tau_lo: np.ndarray  # (K, n) [N·m]
    tau_hi: np.ndarray  # (K, n) [N·m]


class _Observe(NamedTuple):
    """What one arm's step 1 takes, bound once: live MjData views and views of the arm's row
    in the (K, ·) buffers."""

    model: mujoco.MjModel
    data: mujoco.MjData
    state: np.ndarray  # (1 + 2n,) [t, q, v] of the current row
    ee: np.ndarray  # (3,) [m]
    site_pos: np.ndarray  # (3,) data.site_xpos[site]
    jac: np.ndarray  # (3, nv) J of the current row (margins)
    site: int
    m_a: np.ndarray  # (n,) [N·m] M(q) a_ref
    a_ref: np.ndarray  # (n,) [rad/s²] of the current row
    h: np.ndarray  # (n,) [N·m]
    bias: np.ndarray  # (nv,) data.qfrc_bias


class _Integrate(NamedTuple):
    """What one arm's push, hooks and step 2 take, bound once."""

    model: mujoco.MjModel
    data: mujoco.MjData
    qfrc: np.ndarray  # (nv,) data.qfrc_applied
    push_jac: np.ndarray  # (3, nv) the J the push uses: the row's, or scratch without margins
    force: np.ndarray  # (3,) [N] f_ext of the current row
    site: int
    before: tuple[StepHook, ...]
    after: tuple[StepHook, ...]
    push_rows: list[bool]  # per row: a non-zero force
    arm: int  # its index in the batch


class _SegmentPlan(NamedTuple):
    """What a segment of steps of some arms calls, and when (:meth:`BatchLoop._plan`)."""

    observing: tuple[_Observe, ...]
    integrating: tuple[_Integrate, ...]
    #: by phase j % period: the arms at a control step, what copies their τ into ctrl, and
    #: the arms due for a check after the step
    phases: list[tuple[list[int], list[Callable[[], None]], list[int]]]
    period: int  # steps after which the phases repeat


#: Segment plans a batch keeps (distinct arm sets and phases seen; cleared when full).
_PLANS_KEPT = 256


def _reshaped(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``a`` reshaped as a view of its memory (raises where that would need a copy)."""
    return np.reshape(a, shape, copy=False)


def _to_actuators(ctrl: np.ndarray, act: np.ndarray, tau: np.ndarray, gear: np.ndarray) -> None:
    """``ctrl`` of the joints' actuators ``act`` for joint torques ``tau`` [N·m]."""
    ctrl[act] = tau / gear


class BatchLoop:
    """K closed loops (:class:`Arm`) stepped together with ``config`` (module docstring).

    :meth:`reset` (or :meth:`reset_arm` for each arm) must be called before :meth:`step`.
    """

    def __init__(self, arms: Sequence[Arm], config: SimConfig | None = None) -> None:
        if not arms:
            raise SimulationError("a batch needs at least one arm")
        self.arms = tuple(arms)
        self.config = cfg = config or SimConfig()
        n = arms[0].robot.nq
        for i, arm in enumerate(arms):
            arm.trajectory.check_robot(arm.robot)
            if arm.robot.nq != n or arm.robot.mj_model.nv != n:
                raise SimulationError(
                    f"arm {i} ({arm.robot.name}) has nq = {arm.robot.nq}, nv = "
                    f"{arm.robot.mj_model.nv}; every arm of a batch needs nq = nv = {n}")
        self.num_arms, self.n = len(arms), n
        models: dict[int, mujoco.MjModel] = {}
        self.models = [models.setdefault(id(a.robot), _sim_model(a.robot, cfg.dt_s))
                       for a in arms]
        self.datas = [mujoco.MjData(m) for m in self.models]
        self.steps_planned = np.array([cfg.num_steps(a.trajectory.duration) for a in arms])
        self._planned = self.steps_planned.tolist()
        self._allocate()
        self._controllers = arm_controllers([a.controller for a in arms])
        self._controllers.bind(self._qv_now, self._ref_now, self._tau_now)
        offer = getattr(self._controllers, "use_plant_dynamics", None)
        if offer is not None:
            rigid: dict[int, bool] = {}  # per distinct model (arms of one robot share one)
            for a, m in zip(arms, self.models, strict=True):
                if id(m) not in rigid:
                    rigid[id(m)] = rigid_body_plant(a.robot, m)
            offer(PlantDynamics(self.models, self.datas), [a.robot for a in arms],
                  [rigid[id(m)] for m in self.models])
        self.scripted: list[Disturbance | None] = [
            a.disturbance if isinstance(a.disturbance, Disturbance) else None for a in arms]
        self._monitors: list[DivergenceMonitor | None] = [None] * self.num_arms
        self._kernel = self._compiled()
        self._started = [False] * self.num_arms

    # ------------------------------------------------------------------ set-up
    def _compiled(self) -> Kernel | None:
        """The compiled segment of these arms (:mod:`rfp_sim.sim.kernel`) where it is built and
        every arm allows it: a computed-torque law on the plant's own dynamics, no hooks."""
        law_of = getattr(self._controllers, "compiled_law", None)
        law: CompiledLaw | None = None if law_of is None else law_of()
        cfg = self.config
        if law is None or not all(law.from_plant) or self.num_arms > MAX_ARMS or \
                self.n > MAX_JOINTS or max(cfg.control_every, cfg.check_every) > MAX_PERIOD or \
                not kernel_enabled() or any(
                a.hooks is not None and (a.hooks.before_step or a.hooks.after_step)
                for a in self.arms):
            return None
        lay, n = self._layout, self.n
        arrays = []
        for i, arm in enumerate(self.arms):
            act = np.asarray(arm.robot.actuator_ids, dtype=np.int64)
            arrays.append(ArmArrays(
                model=self.models[i], data=self.datas[i], now=self._now[i],
                inp_now=self._inp_now[i], out=self._out[i], inp=self._inp[i], act=act,
                gear=np.ascontiguousarray(self.models[i].actuator_gear[act, 0], dtype=float),
                push_jac=self._integrate_calls[i].push_jac, push_rows=self._push_mask[i],
                gains=law.gains[i], error_sum=law.error_sum[i], integrates=law.integrates[i],
                lo=self._tau_lo[i], hi=self._tau_hi[i], speed_bound=self.speed_bound_rad_s[i],
                site=arm.robot.mj_site_id, last=self._planned[i] - 1))
        self._pushed_mask = np.zeros(self.num_arms, dtype=np.uint8)
        return Kernel(arrays, n=n, width=lay.width, columns=(
            lay.ee.start, lay.m_a.start, lay.bias.start, lay.jac.start, lay.tau.start),
            margins=self.config.compute_margins, control_every=self.config.control_every,
            check_every=self.config.check_every, pushed_last=self._pushed_mask)

    def __getstate__(self) -> dict[str, object]:
        """Refused: the batch's buffers are views of one another and of MuJoCo's data, which a
        copy would cut apart (and the compiled segment holds their addresses)."""
        raise SimulationError("a batched closed loop cannot be pickled or copied (its buffers "
                              "are views of MuJoCo's data); build one in the process that "
                              "runs it")

    @property
    def compiled(self) -> bool:
        """The physics steps run in the compiled kernel (:mod:`rfp_sim.sim.kernel`)."""
        return self._kernel is not None

    def _allocate(self) -> None:
        """The logs with their per-arm views, the reference of every row (the same in every
        run of an arm), and the (K, ·) buffers of the current rows with per-arm views.

        ``_out`` (K, rows, W) holds what a step records, one row per physics step in
        :class:`_Layout`'s columns; ``_inp`` (K, rows, 3n + 3) what it reads, [q_ref,
        v_ctrl, a_ref, f_ext]. ``_now`` (K, W) and ``_inp_now`` (K, 3n + 3) are the current
        rows: MuJoCo and the controllers write into ``_now`` through views, and one
        assignment stores it into ``_out`` (one more loads ``_inp_now``).
        """
        cfg, arms, n, big = self.config, self.arms, self.n, self.num_arms
        rows = int(self.steps_planned.max()) + 1
        dt = cfg.dt_s
        self._layout = lay = _Layout(n)
        self._out = np.zeros((big, rows, lay.width))
        self._inp = np.zeros((big, rows, 3 * n + 3))
        self._v_ref = np.zeros((big, rows, n))
        self._t = np.zeros((big, rows))
        sampled: dict[int, tuple[np.ndarray, ...]] = {}
        for i, arm in enumerate(arms):
            steps, traj = int(self.steps_planned[i]), arm.trajectory
            key = id(traj)
            if key not in sampled:
                t = traj.t[0] + dt * np.arange(steps + 1)  # row `steps` is the state after
                # a step time that is a node up to rounding samples the interval starting there
                q_ref, v_ref, a_ref = traj.sample(snap_to_nodes(t, traj.t))  # (rows, n) each
                v_ctrl = v_ref if cfg.integrator_consistent_reference is False else \
                    traj.sample(t - 0.5 * dt).v  # see "Reference timing" in rfp_sim.sim.loop
                sampled[key] = (t, q_ref, v_ref, v_ctrl, a_ref)
            t, q_ref, v_ref, v_ctrl, a_ref = sampled[key]
            self._t[i, :steps + 1] = t
            self._inp[i, :steps + 1, :3 * n] = np.concatenate([q_ref, v_ctrl, a_ref], axis=1)
            self._v_ref[i, :steps + 1] = v_ref
        lo = np.stack([np.asarray(a.controller.saturation.tau_min, dtype=float) for a in arms])
        hi = np.stack([np.asarray(a.controller.saturation.tau_max, dtype=float) for a in arms])
        self._tau_lo, self._tau_hi = lo, hi  # (K, n) [N·m]
        v_max = np.stack([a.robot.limits.v_max for a in arms])
        #: (K, n) [rad/s]: a joint faster than this ends its arm's run
        self.speed_bound_rad_s = np.where(np.isfinite(v_max), cfg.runaway_speed_factor * v_max,
                                          cfg.runaway_speed_rad_s)
        self._speed_bound_rows = self.speed_bound_rad_s[:, None, :]  # (K, 1, n)
        out, inp = self._out, self._inp
        #: every arm's rows as (K, rows, ·) views (:class:`BatchBuffers`)
        self.buffers = BatchBuffers(
            t=self._t, q_ref=inp[:, :, :n], v_ref=self._v_ref, v_ctrl=inp[:, :, n:2 * n],
            a_ref=inp[:, :, 2 * n:3 * n], f_ext=inp[:, :, 3 * n:], clock=out[:, :, 0],
            q=out[:, :, 1:1 + n], v=out[:, :, 1 + n:1 + 2 * n], tau_cmd=out[:, :, lay.tau],
            jac=_reshaped(out[:, :, lay.jac], (big, rows, 3, n)), m_a=out[:, :, lay.m_a],
            bias=out[:, :, lay.bias], ee=out[:, :, lay.ee], tau_lo=lo, tau_hi=hi)
        self.runs = [self._views(i) for i in range(big)]
        self._push_rows: list[list[bool]] = [[False] * rows for _ in range(big)]
        self._push_mask = np.zeros((big, rows), dtype=np.uint8)  # _push_rows, for the kernel
        self._pushed_last = [False] * big  # qfrc_applied holds the last step's push
        self._row_offset = [0] * big  # in a segment: arm's row - the first arm's row
        self._plans: dict[tuple, _SegmentPlan] = {}
        self._now = now = np.zeros((big, lay.width))
        self._inp_now = inp_now = np.zeros((big, 3 * n + 3))
        self._qv_now = _reshaped(now[:, 1:1 + 2 * n], (big, 2, n))  # [q, v] per arm
        self._ref_now = _reshaped(inp_now[:, :3 * n], (big, 3, n))  # [q_ref, v_ctrl, a_ref]
        self._tau_now = now[:, lay.tau]  # (K, n) τ_cmd, held between control steps [N·m]
        self._extra_torque: np.ndarray | None = None
        self._clipped, self._to_ctrl = self._ctrl_targets()
        self._copies = [c for c in self._to_ctrl if c is not None]
        calls = [self._arm_calls(i) for i in range(big)]
        self._observe_calls = tuple(c[0] for c in calls)
        self._integrate_calls = tuple(c[1] for c in calls)

    def _views(self, i: int) -> RunBuffers:
        """Arm i's rows of the logs as a :class:`RunBuffers` (its rows of :attr:`buffers`)."""
        rows, b = int(self.steps_planned[i]) + 1, self.buffers
        return RunBuffers(
            t=b.t[i, :rows], q_ref=b.q_ref[i, :rows], v_ref=b.v_ref[i, :rows],
            v_ctrl=b.v_ctrl[i, :rows], a_ref=b.a_ref[i, :rows], f_ext=b.f_ext[i, :rows],
            clock=b.clock[i, :rows], q=b.q[i, :rows], v=b.v[i, :rows],
            tau_cmd=b.tau_cmd[i, :rows], jac=b.jac[i, :rows], m_a=b.m_a[i, :rows],
            bias=b.bias[i, :rows], ee=b.ee[i, :rows], tau_lo=b.tau_lo[i], tau_hi=b.tau_hi[i],
            site=self.arms[i].robot.mj_site_id, with_margins=self.config.compute_margins)

    def _arm_calls(self, i: int) -> tuple[_Observe, _Integrate]:
        """Arm i's :class:`_Observe` and :class:`_Integrate`."""
        model, data, n, lay = self.models[i], self.datas[i], self.n, self._layout
        site = self.arms[i].robot.mj_site_id
        hooks = self.arms[i].hooks or StepHooks()
        now, inp_now = self._now[i], self._inp_now[i]
        jac = _reshaped(now[lay.jac], (3, n))
        observe = _Observe(
            model=model, data=data, state=now[:1 + 2 * n], ee=now[lay.ee],
            site_pos=data.site_xpos[site], jac=jac, site=site, m_a=now[lay.m_a],
            a_ref=inp_now[2 * n:3 * n], h=now[lay.bias], bias=data.qfrc_bias)
        integrate = _Integrate(
            model=model, data=data, qfrc=data.qfrc_applied,
            push_jac=jac if self.config.compute_margins else np.zeros((3, n)),
            force=inp_now[3 * n:], site=site, before=tuple(hooks.before_step),
            after=tuple(hooks.after_step), push_rows=self._push_rows[i], arm=i)
        return observe, integrate

    def _ctrl_targets(self) -> tuple[np.ndarray, list[Callable[[], None] | None]]:
        """Where the clipped τ goes: a (K, n) buffer and per arm what copies its row into its
        ``ctrl`` (None where the buffer's row *is* ``ctrl``: one arm whose n actuators are
        joints 0..n-1 with gear 1 clips straight into MuJoCo's ``ctrl``)."""
        n = self.n
        direct = []
        for i, robot in enumerate(a.robot for a in self.arms):
            act = robot.actuator_ids
            gear = self.models[i].actuator_gear[act, 0].copy()
            direct.append(None if self.models[i].nu == n and np.array_equal(act, np.arange(n))
                          and np.all(gear == 1.0) else (act, gear))
        if self.num_arms == 1 and direct[0] is None:
            return _reshaped(self.datas[0].ctrl, (1, n)), [None]
        clipped = np.zeros((self.num_arms, n))
        targets: list[Callable[[], None] | None] = []
        for i, mapped in enumerate(direct):
            ctrl, row = self.datas[i].ctrl, clipped[i]
            if mapped is None:
                targets.append(functools.partial(np.copyto, ctrl, row))
            else:
                act, gear = mapped
                targets.append(functools.partial(_to_actuators, ctrl, act, row, gear))
        return clipped, targets

    # ------------------------------------------------------------------ state
    def run(self, arm: int) -> RunBuffers:
        """Arm ``arm``'s buffers; row ``k`` is its current state (valid unless diverged)."""
        if not self._started[arm]:
            raise SimulationError("reset() must be called before stepping")
        return self.runs[arm]

    def done(self) -> np.ndarray:
        """(K,) bool: the arm reached its planned steps, diverged or was thrown off."""
        return np.array([r.stopped or r.k >= p for r, p in
                         zip(self.runs, self._planned, strict=True)])

    # ------------------------------------------------------------------ runs
    def reset(self, seeds: Sequence[int | None] | None = None) -> None:
        """Restart every arm at its plan's first node (``seeds``: one per arm, or None)."""
        for i in range(self.num_arms):
            self.reset_arm(i, None if seeds is None else seeds[i])

    def reset_arm(self, arm: int, seed: int | None = None, q0: np.ndarray | None = None,
                  v0: np.ndarray | None = None) -> None:
        """Start arm ``arm`` at (q0, v0) (default the first node), at its plan's start.

        ``seed`` seeds the generator a disturbance ``draw`` gets (None: fresh entropy); the
        loop itself is deterministic, so a fixed disturbance ignores it.
        """
        spec, i = self.arms[arm], arm
        q_start = spec.trajectory.q[0] if q0 is None else checked_q0(spec.robot, q0)
        v_start = spec.trajectory.v[0] if v0 is None else checked_v0(spec.robot, v0)
        if spec.disturbance is not None and not isinstance(spec.disturbance, Disturbance):
            self.scripted[i] = spec.disturbance(np.random.default_rng(seed))
        run, scripted = self.runs[i], self.scripted[i]
        steps = self._planned[i]
        f_ext = np.zeros((steps + 1, 3)) if scripted is None else \
            np.asarray(scripted.force_world(run.t - spec.trajectory.t[0]), dtype=float)
        if f_ext.shape != (steps + 1, 3) or not np.all(np.isfinite(f_ext)):
            raise SimulationError(f"disturbance must give finite (K, 3) forces, got {f_ext.shape}")
        model, data = self.models[i], self.datas[i]
        mujoco.mj_resetData(model, data)
        data.qpos[:] = q_start
        data.qvel[:] = v_start
        spec.controller.reset(self.config.dt_s * self.config.control_every)
        self._controllers.reset(i)
        self._monitors[i] = DivergenceMonitor(data, self.speed_bound_rad_s[i])
        if self._kernel is not None:
            self._kernel.rebase(i, self._monitors[i].base)  # type: ignore[union-attr]
        run.f_ext[:] = f_ext
        pushed = np.any(f_ext != 0.0, axis=1)
        self._push_rows[i][:steps + 1] = pushed.tolist()
        self._push_mask[i, :steps + 1] = pushed
        self._pushed_last[i] = False  # mj_resetData cleared qfrc_applied
        self._now[i] = 0.0
        run.restart()
        self._started[i] = True
        self._segment([i], [0], 0, observe_first=True)
        run.observed = 0

    def step(self, steps: int = 1, extra_force: np.ndarray | None = None,
             extra_torque: np.ndarray | None = None,
             arms: np.ndarray | None = None) -> np.ndarray:
        """Advance each arm (of ``arms``, a (K,) bool mask; default all) up to ``steps``
        physics steps; returns how many each ran (K,) (fewer at its end, on divergence or when
        thrown off its path, 0 once done or not moved).

        ``extra_force`` (K, 3) [N, world] (or one (3,) for every arm) is added to each arm's
        scripted disturbance on these steps; ``extra_torque`` (K, n) [N·m] is added to each
        arm's command before saturation at each control step among them (and is part of the
        logged τ_cmd).
        """
        runs, big, planned = self.runs, self.num_arms, self._planned
        if not all(self._started):
            raise SimulationError("reset() must be called before stepping")
        steps = max(int(steps), 0)
        k0 = [r.k for r in runs]
        moving, rows, ends = [], [], []
        for i, (run, k, planned_i) in enumerate(zip(runs, k0, planned, strict=True)):
            if (arms is None or arms[i]) and not run.stopped and k < planned_i and steps:
                moving.append(i)
                rows.append(k)
                ends.append(min(k + steps, planned_i))
        if extra_force is not None and moving:
            force = np.asarray(extra_force, dtype=float)
            if force.shape != (big, 3) and force.shape != (3,):
                force = np.broadcast_to(force, (big, 3))
            self._add_force(force, moving, rows, ends)
        self._extra_torque = None if extra_torque is None else \
            np.ascontiguousarray(np.broadcast_to(np.asarray(extra_torque, dtype=float),
                                                 (big, self.n)))
        if len(moving) == big:
            self._advance(moving, rows, ends)
        elif moving:
            with np.errstate(invalid="ignore", over="ignore"):  # rows of other arms: unused
                self._advance(moving, rows, ends)
        return np.array([r.k - k for r, k in zip(runs, k0, strict=True)])

    def _add_force(self, force: np.ndarray, arms: list[int], rows: list[int],
                   ends: list[int]) -> None:
        """Add ``force`` (K, 3) [N] (or one (3,) for all) to the f_ext rows
        ``rows[j]:ends[j]`` of each arm of ``arms`` and mark which of them push; one
        operation over the arms when they all move the same number of steps, slices for one
        arm."""
        n, f_ext = self.n, self.buffers.f_ext
        if len(arms) == 1:
            i, k, end = arms[0], rows[0], ends[0]
            rows_i = f_ext[i, k:end]  # (B, 3) a view
            rows_i += force if force.ndim == 1 else force[i]
            pushed_i = np.logical_or.reduce(rows_i != 0.0, axis=1)  # (B,)
            self._push_mask[i, k:end] = pushed_i
            if self._kernel is None:
                self._push_rows[i][k:end] = pushed_i.tolist()
            self._inp_now[i, 3 * n:] = rows_i[0]
            return
        if force.ndim == 1:
            force = np.broadcast_to(force, (self.num_arms, 3))
        steps = ends[0] - rows[0]
        if any(e - r != steps for r, e in zip(rows, ends, strict=True)):
            for i, k, end in zip(arms, rows, ends, strict=True):
                self._add_force(force, [i], [k], [end])
            return
        at = np.asarray(arms)[:, None]  # (M, 1)
        span = np.asarray(rows)[:, None] + np.arange(steps)  # (M, B)
        block = f_ext[at, span]  # (M, B, 3) a copy
        block += force[at[:, 0]][:, None, :]
        f_ext[at, span] = block
        pushed = np.logical_or.reduce(block != 0.0, axis=2)  # (M, B)
        self._push_mask[at, span] = pushed
        if self._kernel is None:  # the Python loop reads lists
            for j, (i, k, end) in enumerate(zip(arms, rows, ends, strict=True)):
                self._push_rows[i][k:end] = pushed[j].tolist()
        self._inp_now[at[:, 0], 3 * n:] = block[:, 0]

    def _advance(self, arms: list[int], rows: list[int], ends: list[int]) -> None:
        """Physics steps of ``arms`` from their ``rows`` to their ``ends``, in segments of the
        steps all of them still have to go; an arm that ends leaves the next segment."""
        runs = self.runs
        while arms:
            left = [e - r for e, r in zip(ends, rows, strict=True)]
            count = min(left)
            done, stopped = self._segment(arms, rows, count)
            if not stopped and done == max(left):  # every arm is at its end
                for i, end in zip(arms, ends, strict=True):
                    runs[i].k = runs[i].observed = end
                return
            rows = [r + done for r in rows]
            if stopped:
                kept = [j for j, i in enumerate(arms) if i not in stopped]
                arms, rows, ends = [arms[j] for j in kept], [rows[j] for j in kept], \
                    [ends[j] for j in kept]
                if arms:  # the others' next rows: step 1 was left for after the check
                    self._segment(arms, rows, 0, observe_first=True)
            for i, r in zip(arms, rows, strict=True):
                runs[i].k = runs[i].observed = r
            kept = [j for j, (r, e) in enumerate(zip(rows, ends, strict=True)) if r < e]
            arms, rows, ends = [arms[j] for j in kept], [rows[j] for j in kept], \
                [ends[j] for j in kept]

    # ------------------------------------------------------------------ physics steps
    def _segment(self, arms: list[int], ks: list[int], count: int,
                 observe_first: bool = False) -> tuple[int, set[int]]:
        """``count`` physics steps of ``arms`` from their rows ``ks`` (step 1 of those rows
        first with ``observe_first``, else it has run); returns the steps done and the arms
        that ended (the segment stops after the step where one did).

        Each step: τ_cmd of the arms at a control step (+ the extra torque), clipped into
        ``ctrl``; the row stored; the push J^T f at each pushed arm's EE point into
        ``qfrc_applied`` (``mju_mulMatTVec``: what ``mj_applyFT`` computes for a force at the
        site point); hooks and ``mj_step2``; the checks; then step 1 of the next row (kinematics,
        [t, q, v], EE position, and with margins J, M a_ref and h) into ``_now``.
        """
        if self._kernel is not None:
            return self._compiled_segment(arms, ks, count, observe_first)
        big, margins = self.num_arms, self.config.compute_margins
        k_first, offset = ks[0], self._row_offset  # arm i's row: k_first + j + offset[i]
        one_row = True
        for i, k in zip(arms, ks, strict=True):
            offset[i] = k - k_first
            one_row = one_row and k == k_first
        sel: slice | list[int] = slice(None) if one_row and len(arms) == big else arms
        base: int | np.ndarray = k_first if one_row else np.asarray(ks)  # row = base + j
        observing, integrating, phases, period = self._plan(arms, ks, count, one_row)
        last_at: dict[int, list[int]] = {}  # j: arms whose last step is their row + j
        for i, k in zip(arms, ks, strict=True):
            if self._planned[i] - 1 - k < count:
                last_at.setdefault(self._planned[i] - 1 - k, []).append(i)
        out, inp, now, inp_now = self._out, self._inp, self._now, self._inp_now
        tau, clipped = self._tau_now, self._clipped
        lo, hi, extra, full = self._tau_lo, self._tau_hi, self._extra_torque, sel == slice(None)
        command, pushed_last = self._controllers.command, self._pushed_last
        maximum, minimum, mul_jt = np.maximum, np.minimum, mujoco.mju_mulMatTVec
        step1, step2, get_state, jac_site, mul_m = mujoco.mj_step1, mujoco.mj_step2, \
            mujoco.mj_getState, mujoco.mj_jacSite, mujoco.mj_mulM
        spec = _STATE_SPEC
        for j in range(count + 1):
            if j or observe_first:  # step 1 of row base + j
                inp_now[sel] = inp[sel, base + j]
                for model, data, state, ee, site_pos, jac, site, m_a, a_ref, h, bias in observing:
                    step1(model, data)
                    get_state(model, data, state, spec)
                    ee[:] = site_pos
                    if margins:
                        jac_site(model, data, jac, None, site)
                        mul_m(model, data, m_a, a_ref)
                        h[:] = bias
            if j == count:
                break
            due, copies, checks = phases[j % period]
            if due:
                command(due)
                if extra is not None:
                    if len(due) == big:
                        tau += extra
                    else:
                        tau[due] += extra[due]
                minimum(maximum(tau, lo, out=clipped), hi, out=clipped)
                if copies:
                    for copy in copies:
                        copy()
            out[sel, base + j] = now if full else now[sel]
            kj = k_first + j
            for model, data, qfrc, push_jac, force, site, before, after, push_rows, i \
                    in integrating:
                k = kj + offset[i]
                if push_rows[k]:
                    if not margins:  # J of the current kinematics
                        jac_site(model, data, push_jac, None, site)
                    mul_jt(qfrc, push_jac, force)
                    pushed_last[i] = True
                elif pushed_last[i]:
                    qfrc.fill(0.0)
                    pushed_last[i] = False
                if before:
                    for hook in before:
                        hook(k, data)
                step2(model, data)
                if after:
                    for hook in after:
                        hook(k, data)
            if j in last_at:
                checks = sorted(set(checks) | set(last_at[j]))
            if checks:
                stopped = self._check(checks, [kj + offset[i] for i in checks], one_row)
                if stopped:
                    return j + 1, stopped
        out[sel, base + count] = now if full else now[sel]
        return count, set()

    def _compiled_segment(self, arms: list[int], ks: list[int], count: int,
                          observe_first: bool) -> tuple[int, set[int]]:
        """:meth:`_segment` in the compiled kernel: it stops after a step whose check flagged
        an arm, and the check itself (:meth:`_check`) runs here."""
        kernel, every, planned = self._kernel, self.config.check_every, self._planned
        assert kernel is not None
        pushed, pushed_last = self._pushed_mask, self._pushed_last
        for i in arms:
            pushed[i] = pushed_last[i]
        done, rows, first = 0, list(ks), observe_first
        chunk = max(1, STEPS_PER_CALL // len(arms))  # a signal waits for one call at most
        try:
            while True:
                part = min(count - done, chunk)
                ran, flagged = kernel.segment(arms, rows, part, first, self._extra_torque)
                done += ran
                rows = [r + ran for r in rows]
                if flagged:
                    last = [r - 1 for r in rows]
                    due = [(i, r) for i, r in zip(arms, last, strict=True)
                           if (r + 1) % every == 0 or r == planned[i] - 1]
                    stopped = self._check([i for i, _ in due], [r for _, r in due], False)
                    if stopped:
                        return done, stopped
                    first = True  # the next rows' step 1 is still to run
                elif done == count:
                    return done, set()
                else:
                    first = False  # the call ended with the next rows' step 1
        finally:
            for i in arms:
                pushed_last[i] = bool(pushed[i])

    def _plan(self, arms: list[int], ks: list[int], count: int, one_row: bool
              ) -> _SegmentPlan:
        """The per-arm calls of ``arms`` and, by phase, which of them are due for control
        and for a check in a segment of ``count`` steps from rows ``ks`` (``one_row``: all
        equal): the same for every segment of these arms at these phases, so kept (a bounded
        cache)."""
        every, check_every = self.config.control_every, self.config.check_every
        phases = (ks[0] % every, ks[0] % check_every) if one_row else \
            (tuple(k % every for k in ks), tuple(k % check_every for k in ks))
        period = math.lcm(every, check_every)
        key = (tuple(arms), phases, min(period, count))
        plan = self._plans.get(key)
        if plan is not None:
            return plan
        if len(arms) == self.num_arms:
            observing, integrating = self._observe_calls, self._integrate_calls
        else:
            observing = tuple(self._observe_calls[i] for i in arms)
            integrating = tuple(self._integrate_calls[i] for i in arms)
        table = []
        for p in range(min(period, count)):
            due = [i for i, k in zip(arms, ks, strict=True) if (k + p) % every == 0]
            copies = [c for c in (self._to_ctrl[i] for i in due) if c is not None]
            checks = [i for i, k in zip(arms, ks, strict=True) if (k + p + 1) % check_every == 0]
            table.append((due, copies, checks))
        if len(self._plans) >= _PLANS_KEPT:
            self._plans.clear()
        plan = self._plans[key] = _SegmentPlan(observing, integrating, table, period)
        return plan

    def _check(self, arms: list[int], rows: list[int], one_row: bool) -> set[int]:
        """MuJoCo's instability counters and the speed bound of ``arms`` after their ``rows``
        (every ``check_every`` steps of each arm and at its last step); the arms that ended
        here. Arms at one row are first tested at once, on the block of rows since the last
        check (``one_row``: all ``rows`` are known to be equal)."""
        k, every, n = rows[0], self.config.check_every, self.n
        block: np.ndarray | None = None
        if one_row or all(r == k for r in rows):
            start = k - k % every
            idx: slice | list[int] = slice(None) if len(arms) == self.num_arms else arms
            block = self._out[idx, start:k + 1, 1 + n:1 + 2 * n]  # (R, B, n) v [rad/s]
            bound = self._speed_bound_rows[idx]
        elif all(r % every == every - 1 for r in rows):  # whole blocks at different rows
            at = np.asarray(arms)
            span = np.asarray(rows)[:, None] + np.arange(1 - every, 1)  # (R, B)
            block = self._out[at[:, None], span, 1 + n:1 + 2 * n]  # (R, B, n) v [rad/s]
            bound = self._speed_bound_rows[at]
        if block is not None and \
                np.count_nonzero(np.abs(block) <= bound) == block.size:
            monitors = self._monitors
            for i in arms:
                if monitors[i].unstable():  # type: ignore[union-attr]
                    break
            else:
                return set()
        return {i for i, k in zip(arms, rows, strict=True) if self._check_arm(i, k)}

    def _check_arm(self, i: int, k: int) -> bool:
        """One arm's check after step k (see :meth:`_check`); True if its run ended."""
        every, dt, run = self.config.check_every, self.config.dt_s, self.runs[i]
        monitor = self._monitors[i]
        assert monitor is not None
        start = k - k % every
        if monitor.unstable():  # MuJoCo reset the data: its clock jumped back
            jumped = np.flatnonzero(
                np.abs(run.clock[start:k + 1] - dt * np.arange(start, k + 1)) > 0.5 * dt)
            run.k = start + int(jumped[0]) if jumped.size else k + 1
            run.reason = monitor.warning() or "MuJoCo instability warning"
            return True
        bad = monitor.runaway(run.v[start:k + 1])
        if bad is None:
            return False
        self._runaway(i, start + bad[0], bad[1])
        return True

    def _runaway(self, i: int, row: int, reason: str) -> None:
        """End arm i's run at ``row``, whose speed is non-finite or beyond the bound: diverged,
        or thrown off its path if the energy balance holds (:mod:`rfp_sim.sim.loop`)."""
        run = self.runs[i]
        finite = bool(np.all(np.isfinite(run.v[row])) and np.all(np.isfinite(run.q[row])))
        run.k = row + (1 if finite else 0)
        if not finite:
            run.reason = reason
            return
        rows = slice(0, row + 1)
        balance = energy_balance(self.models[i], run.site, run.q[rows], run.v[rows],
                                 np.clip(run.tau_cmd[rows], run.tau_lo, run.tau_hi),
                                 run.f_ext[rows], self.config.dt_s)
        if not balance.finite:
            run.reason = (f"{reason}, with an energy balance that is not a number (a torque or "
                          "force that is NaN or infinite)")
        elif balance.numerical:
            run.reason = (f"{reason}, with {balance.created_j:.3g} J of energy that neither the "
                          f"initial state, the motors nor the push supplied (energy scale "
                          f"{balance.scale_j:.3g} J)")
        else:
            run.thrown_off = (f"{reason}; its energy is accounted for (the motors and the push "
                              f"supplied {balance.supplied_j:.3g} J)")

    # ------------------------------------------------------------------ logs
    def ee_planned(self, arm: int) -> np.ndarray:
        """FK of arm ``arm``'s reference at every row (rows, 3) [m], computed once per plan
        and plant (:func:`~rfp_sim.sim.buffers.planned_ee_of`: arms with the same plant and
        plan share it)."""
        spec = self.arms[arm]
        return planned_ee_of(spec.robot, spec.trajectory, self.config.dt_s,
                             self.runs[arm].q_ref)

    def log(self, arm: int) -> SimLog:
        """The :class:`SimLog` of arm ``arm``'s steps completed so far."""
        run = self.run(arm)
        return run.assemble(self.arms[arm].robot, self.config.dt_s,
                            int(self.steps_planned[arm]), self.ee_planned(arm))

    def logs(self) -> list[SimLog]:
        """Every arm's :class:`SimLog`; the margins of arms with the same plant are computed
        in one batched call over all their rows."""
        margins: dict[int, StateMargins] = {}
        if self.config.compute_margins:
            by_robot: dict[int, list[int]] = {}
            for i, arm in enumerate(self.arms):
                by_robot.setdefault(id(arm.robot), []).append(i)
            for group in by_robot.values():
                margins.update(self._group_margins(group))
        return [self.run(i).assemble(self.arms[i].robot, self.config.dt_s,
                                     int(self.steps_planned[i]), self.ee_planned(i),
                                     margins.get(i)) for i in range(self.num_arms)]

    def _group_margins(self, group: list[int]) -> dict[int, StateMargins]:
        """Margins of the completed rows of arms with one plant, in one call, split per arm."""
        runs = [self.run(i) for i in group]
        robot = self.arms[group[0]].robot
        done = [r.k for r in runs]
        jac = np.concatenate([r.jac[:k, :, :robot.nq] for r, k in zip(runs, done, strict=True)])
        tau = np.concatenate([r.tau_required(slice(0, k)) for r, k in
                              zip(runs, done, strict=True)])
        force = np.concatenate([r.f_ext[:k] for r, k in zip(runs, done, strict=True)])
        whole = state_margins(robot, jac, tau, force)
        ends = np.cumsum([0, *done])
        return {i: StateMargins(*(np.asarray(a)[ends[j]:ends[j + 1]] for a in whole))
                for j, i in enumerate(group)}
