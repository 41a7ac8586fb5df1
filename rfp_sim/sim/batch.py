r"""K closed loops stepped in lock-step: the stepping core of every simulation.

:class:`BatchLoop` steps K arms — each its own plant, plan, controller, scripted disturbance
and hooks, all with one :class:`~rfp_sim.sim.config.SimConfig` — through the physics step of
:mod:`rfp_sim.sim.loop` (whose module docstring is the specification: step 1, control,
push, step 2, hooks, divergence and thrown-off detection). One arm is the case K = 1:
:class:`~rfp_sim.sim.loop.ClosedLoop` is a view of a one-arm :class:`BatchLoop`.

What is vectorised over the arms. Each physics step keeps one ``mj_step1`` and one
``mj_step2`` per arm (and the RNEA of each arm's controller, the hooks, and with margins
``mj_jacSite`` and ``mj_mulM``); everything between those calls works on (K, ·) arrays:

- each arm's ``mj_step1`` writes its time, q and v with one ``mj_getState`` into row i of a
  (K, 1 + 2n) buffer, its EE position, M(q) a_ref and h(q, v) into a (K, 3 + 2n) buffer and
  its EE Jacobian into (K, 3, nv), through views made once (MjData arrays are persistent);
  one assignment per buffer then stores the K rows in the (K, rows, ·) logs;
- the controllers' arithmetic on (K, n) (:class:`~rfp_sim.sim.controller.ArmControllers`),
  the extra torques, the saturation :math:`\min(\max(\tau, \tau_{min}), \tau_{max})`;
- the push :math:`J_{site}(q_k)^T f_k` for all arms from the stored Jacobians (the generalised
  force ``mj_applyFT`` computes for a force at the site point), copied into each pushed arm's
  ``qfrc_applied``;
- the speed bound check over a block of rows of all arms at once, and at :meth:`logs` the
  margins of all arms' rows in one :func:`~rfp_sim.plan.margins.state_margins` call.

Elementwise operations round each entry the same whatever the number of rows, so an arm gives
the same numbers stepped alone or among others. Arms end on their own (their plan's end, a
divergence, thrown off its path) and keep their logs; the others go on. :meth:`step` may move
a subset of the arms (``arms``), and :meth:`reset_arm` restarts one, so arms can be at
different steps (a vector environment's autoreset); rows are then stored by fancy indexing.
All arms need the same number of joints n, with nq = nv = n.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from rfp_sim.disturbance.profiles import Disturbance
from rfp_sim.errors import SimulationError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import StateMargins, state_margins
from rfp_sim.plan.node_times import snap_to_nodes
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim.arm_controllers import arm_controllers
from rfp_sim.sim.buffers import RunBuffers, planned_ee
from rfp_sim.sim.config import SimConfig
from rfp_sim.sim.controller import Controller
from rfp_sim.sim.divergence import DivergenceMonitor
from rfp_sim.sim.energy import energy_balance
from rfp_sim.sim.hooks import StepHooks
from rfp_sim.sim.initial_state import checked_q0, checked_v0
from rfp_sim.sim.log import SimLog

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


class _Rows:
    """Where the running arms' current rows are: ``sel`` picks them in the (K, ·) buffers and
    ``at`` in the (K, rows, ·) logs (basic slicing when every arm runs at one step ``k``)."""

    def __init__(self, arms: list[int], ks: np.ndarray, every_arm: bool,
                 lasts: np.ndarray) -> None:
        self.arms = arms
        self.ks = np.array(ks)  # (R,) row of each running arm
        self.aligned = bool(np.all(self.ks == self.ks[0]))
        self.k = int(self.ks[0])
        self.sel: slice | np.ndarray = slice(None) if self.aligned and every_arm else \
            np.asarray(arms)
        self.lasts = {int(lasts[i]) for i in arms}  # last step of each arm
        self._place()

    def _place(self) -> None:
        self.at: tuple = (self.sel, self.k if self.aligned else self.ks)
        self.next_at: tuple = (self.sel, self.k + 1 if self.aligned else self.ks + 1)

    def advance(self) -> None:
        """Every running arm moved one row on."""
        self.k += 1
        if self.aligned:
            self.at, self.next_at = self.next_at, (self.sel, self.k + 1)
        else:
            self.ks += 1
            self._place()

    def row_list(self) -> list[int]:
        """Each running arm's row."""
        return [self.k] * len(self.arms) if self.aligned else (self.ks).tolist()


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
        self._allocate()
        self._controllers = arm_controllers([a.controller for a in arms])
        self.scripted: list[Disturbance | None] = [
            a.disturbance if isinstance(a.disturbance, Disturbance) else None for a in arms]
        self._monitors: list[DivergenceMonitor | None] = [None] * self.num_arms
        self._started = [False] * self.num_arms
        self._ee_planned: list[np.ndarray | None] = [None] * self.num_arms

    # ------------------------------------------------------------------ set-up
    def _allocate(self) -> None:
        """The (K, rows, ·) logs with their per-arm views, the reference of every row (the
        same in every run of an arm), and the (K, ·) buffers with views of each row."""
        cfg, arms, n, big = self.config, self.arms, self.n, self.num_arms
        rows = int(self.steps_planned.max()) + 1
        dt = cfg.dt_s
        self._state_log = np.zeros((big, rows, 1 + 2 * n))  # [t, q, v] per row
        self._kin_log = np.zeros((big, rows, 3 + 2 * n))  # [ee, M a_ref, h] per row
        self._jac_log = np.zeros((big, rows, 3, n))
        self._tau_log = np.zeros((big, rows, n))
        self._ref_log = np.zeros((big, rows, 3, n))  # [q_ref, v_ctrl, a_ref] per row
        self._v_ref = np.zeros((big, rows, n))
        self._f_ext = np.zeros((big, rows, 3))
        self._pushes = np.zeros((big, rows), dtype=bool)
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
            self._ref_log[i, :steps + 1] = np.stack([q_ref, v_ctrl, a_ref], axis=1)
            self._v_ref[i, :steps + 1] = v_ref
        lo = np.stack([np.asarray(a.controller.saturation.tau_min, dtype=float) for a in arms])
        hi = np.stack([np.asarray(a.controller.saturation.tau_max, dtype=float) for a in arms])
        self._tau_lo, self._tau_hi = lo, hi  # (K, n) [N·m]
        v_max = np.stack([a.robot.limits.v_max for a in arms])
        #: (K, n) [rad/s]: a joint faster than this ends its arm's run
        self.speed_bound_rad_s = np.where(np.isfinite(v_max), cfg.runaway_speed_factor * v_max,
                                          cfg.runaway_speed_rad_s)
        self.runs = [self._views(i) for i in range(big)]
        # (K, ·) buffers of the arms' current rows, and per-arm views made once
        self._state_now = np.zeros((big, 1 + 2 * n))
        self._qv_now = self._state_now[:, 1:].reshape(big, 2, n)  # a view: [q, v] per arm
        assert np.shares_memory(self._qv_now, self._state_now)
        self._kin_now = np.zeros((big, 3 + 2 * n))
        self._jac_now = np.zeros((big, 3, n))
        self._ref_now = np.zeros((big, 3, n))
        self._tau_now = np.zeros((big, n))  # τ_cmd held between control steps
        self._clipped = np.zeros((big, n))
        self._push_now = np.zeros((big, n))  # J^T f [N·m]
        self._extra_torque: np.ndarray | None = None
        self._per_arm = [self._arm_views(i) for i in range(big)]

    def _views(self, i: int) -> RunBuffers:
        """Arm i's rows of the logs as a :class:`RunBuffers`."""
        n, rows = self.n, int(self.steps_planned[i]) + 1
        state, kin, ref = self._state_log[i, :rows], self._kin_log[i, :rows], \
            self._ref_log[i, :rows]
        return RunBuffers(
            t=self._t[i, :rows], q_ref=ref[:, 0], v_ref=self._v_ref[i, :rows], v_ctrl=ref[:, 1],
            a_ref=ref[:, 2], f_ext=self._f_ext[i, :rows], clock=state[:, 0],
            q=state[:, 1:1 + n], v=state[:, 1 + n:], tau_cmd=self._tau_log[i, :rows],
            jac=self._jac_log[i, :rows], m_a=kin[:, 3:3 + n], bias=kin[:, 3 + n:],
            ee=kin[:, :3], tau_lo=self._tau_lo[i], tau_hi=self._tau_hi[i],
            site=self.arms[i].robot.mj_site_id, with_margins=self.config.compute_margins)

    def _arm_views(self, i: int) -> tuple:
        """What the per-arm calls of one physics step take, bound once."""
        model, data, robot, n = self.models[i], self.datas[i], self.arms[i].robot, self.n
        site = robot.mj_site_id
        act = robot.actuator_ids
        gear = model.actuator_gear[act, 0].copy()
        direct = bool(np.array_equal(act, np.arange(n)) and np.all(gear == 1.0))
        hooks = self.arms[i].hooks or StepHooks()
        kin = self._kin_now[i]
        return (model, data, site, data.site_xpos[site], data.qfrc_bias, data.qfrc_applied,
                data.ctrl, None if direct else (act, gear), tuple(hooks.before_step),
                tuple(hooks.after_step), self._state_now[i], kin[:3], kin[3:3 + n],
                kin[3 + n:], self._jac_now[i], self._ref_now[i, 2], self._clipped[i],
                self._push_now[i])

    # ------------------------------------------------------------------ state
    def run(self, arm: int) -> RunBuffers:
        """Arm ``arm``'s buffers; row ``k`` is its current state (valid unless diverged)."""
        if not self._started[arm]:
            raise SimulationError("reset() must be called before stepping")
        return self.runs[arm]

    def done(self) -> np.ndarray:
        """(K,) bool: the arm reached its planned steps, diverged or was thrown off."""
        return np.array([r.stopped or r.k >= int(p) for r, p in
                         zip(self.runs, self.steps_planned, strict=True)])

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
        steps = int(self.steps_planned[i])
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
        run.f_ext[:] = f_ext
        self._pushes[i, :steps + 1] = np.any(f_ext != 0.0, axis=1)
        self._tau_now[i] = 0.0
        self._tau_log[i] = 0.0
        run.restart()
        self._started[i] = True
        self._observe(_Rows([i], np.zeros(1, dtype=int), self.num_arms == 1,
                            self.steps_planned - 1))
        run.observed = 0

    def step(self, steps: int = 1, extra_force: np.ndarray | None = None,
             extra_torque: np.ndarray | None = None,
             arms: np.ndarray | None = None) -> np.ndarray:
        """Advance each arm (of ``arms``, a (K,) bool mask; default all) up to ``steps``
        physics steps; returns how many each ran (K,) (fewer at its end, on divergence or when
        thrown off its path, 0 once done or not moved).

        ``extra_force`` (K, 3) [N, world] is added to each arm's scripted disturbance on these
        steps; ``extra_torque`` (K, n) [N·m] is added to each arm's command before saturation
        at each control step among them (and is part of the logged τ_cmd).
        """
        runs, big = self.runs, self.num_arms
        if not all(self._started):
            raise SimulationError("reset() must be called before stepping")
        k0 = np.array([r.k for r in runs])
        k1 = np.minimum(k0 + max(int(steps), 0), self.steps_planned)
        moving = [i for i in range(big) if (arms is None or arms[i]) and not runs[i].stopped
                  and k1[i] > k0[i]]
        if extra_force is not None:
            force = np.broadcast_to(np.asarray(extra_force, dtype=float), (big, 3))
            for i in moving:
                rows = slice(int(k0[i]), int(k1[i]))
                runs[i].f_ext[rows] += force[i]
                self._pushes[i, rows] = np.any(runs[i].f_ext[rows] != 0.0, axis=1)
        self._extra_torque = None if extra_torque is None else \
            np.broadcast_to(np.asarray(extra_torque, dtype=float), (big, self.n))
        if moving:
            with np.errstate(invalid="ignore", over="ignore"):  # rows of ended arms: unused
                self._advance(moving, k0, k1)
        return np.array([r.k for r in runs]) - k0

    def _advance(self, moving: list[int], k0: np.ndarray, k1: np.ndarray) -> None:
        """Physics steps of the ``moving`` arms from k0 to k1 (K,) (or to their end): control,
        push and step 2 of each arm's row, the checks, then step 1 of the next row."""
        runs, lasts = self.runs, self.steps_planned - 1
        running = moving
        left = {i: int(k1[i] - k0[i]) for i in moving}  # steps each arm has to go
        rows = _Rows(running, k0[running], len(running) == self.num_arms, lasts)
        j, change = 0, min(left.values())
        while running:
            self._control(rows)
            self._integrate(rows)
            stopped = self._check(rows)
            j += 1
            if stopped:
                running = [i for i in running if i not in stopped]
                if running:
                    rows = _Rows(running, k0[running] + j - 1, False, lasts)
            if running:
                self._observe(rows, advance=True)
                rows.advance()
            if j == change and running:
                for i in running:
                    if left[i] == j:
                        runs[i].k = runs[i].observed = int(k1[i])
                running = [i for i in running if left[i] > j]
                if running:
                    rows = _Rows(running, k0[running] + j, False, lasts)
                    change = min(left[i] for i in running)

    # ------------------------------------------------------------------ one physics step
    def _observe(self, rows: _Rows, *, advance: bool = False) -> None:
        """Step 1 of the state at each running arm's row (+1 with ``advance``): kinematics,
        [t, q, v], EE position, and with margins J, M a_ref and h."""
        at = rows.next_at if advance else rows.at
        sel = rows.sel
        self._ref_now[sel] = self._ref_log[at]  # [q_ref, v_ctrl, a_ref] of the new rows
        margins, per_arm = self.config.compute_margins, self._per_arm
        step1, get_state, jac_site, mul_m = mujoco.mj_step1, mujoco.mj_getState, \
            mujoco.mj_jacSite, mujoco.mj_mulM
        for i in rows.arms:
            (model, data, site, site_pos, bias, _, _, _, _, _, state, ee, m_a, h, jac, a_ref,
             _, _) = per_arm[i]
            step1(model, data)
            get_state(model, data, state, _STATE_SPEC)
            ee[:] = site_pos
            if margins:
                jac_site(model, data, jac, None, site)
                mul_m(model, data, m_a, a_ref)
                h[:] = bias
        self._state_log[at] = self._state_now[sel]
        self._kin_log[at] = self._kin_now[sel]
        if margins:
            self._jac_log[at] = self._jac_now[sel]

    def _control(self, rows: _Rows) -> None:
        """τ_cmd of the arms at a control step (+ the extra torque), clipped; the held τ_cmd
        of every running arm is logged."""
        every = self.config.control_every
        if rows.aligned:
            due = rows.arms if rows.k % every == 0 else []
        else:
            due = [i for i, k in zip(rows.arms, rows.ks.tolist(), strict=True) if k % every == 0]
        tau = self._tau_now
        if due:
            self._controllers.command(due, self._qv_now, self._ref_now, tau)
            extra = self._extra_torque
            if extra is not None:
                if len(due) == self.num_arms:
                    tau += extra
                else:
                    tau[due] += extra[due]
            clipped = self._clipped
            np.minimum(np.maximum(tau, self._tau_lo, out=clipped), self._tau_hi, out=clipped)
            per_arm = self._per_arm
            for i in due:
                view = per_arm[i]
                ctrl, mapped, clipped_i = view[6], view[7], view[16]
                if mapped is None:  # actuators are joints 0..n-1 with gear 1
                    ctrl[:] = clipped_i
                else:
                    ctrl[mapped[0]] = clipped_i / mapped[1]
        self._tau_log[rows.at] = tau[rows.sel]

    def _integrate(self, rows: _Rows) -> None:
        """The push J^T f at each arm's EE point into ``qfrc_applied``, the hooks and
        ``mj_step2``."""
        pushes = self._pushes[rows.at].tolist()
        push: np.ndarray | None
        if any(pushes):
            jac, push = self._jac_now, self._push_now  # push: (K, nv) or None
            if not self.config.compute_margins:  # J of the pushed arms' current kinematics
                for i, pushed in zip(rows.arms, pushes, strict=True):
                    if pushed:
                        view = self._per_arm[i]
                        mujoco.mj_jacSite(view[0], view[1], view[14], None, view[2])
            f = self._f_ext[rows.at]  # (R, 3) [N]
            if isinstance(rows.sel, np.ndarray):  # some arms: J^T f of theirs only
                jac, push = jac[rows.sel], None
            push = np.einsum("kc,kcj->kj", f, jac, out=push)  # (R, nv) [N·m] J^T f per arm
            if push is not self._push_now:
                self._push_now[rows.sel] = push
        runs, per_arm, step2 = self.runs, self._per_arm, mujoco.mj_step2
        for i, k, pushed in zip(rows.arms, rows.row_list(), pushes, strict=True):
            view = per_arm[i]
            model, data, qfrc, before, after = view[0], view[1], view[5], view[8], view[9]
            run = runs[i]
            if pushed:
                qfrc[:] = view[17]
                run.pushed_last = True
            elif run.pushed_last:
                qfrc.fill(0.0)
                run.pushed_last = False
            for hook in before:
                hook(k, data)
            step2(model, data)
            for hook in after:
                hook(k, data)

    def _check(self, rows: _Rows) -> set[int]:
        """MuJoCo's instability counters and the speed bound, every ``check_every`` steps of
        each arm and at its last step; the arms that ended here."""
        every, last = self.config.check_every, self.steps_planned - 1
        if rows.aligned and (rows.k + 1) % every != 0 and rows.k not in rows.lasts:
            return set()
        due = [(i, k) for i, k in zip(rows.arms, rows.row_list(), strict=True)
               if (k + 1) % every == 0 or k == last[i]]
        if not due:
            return set()
        monitors = self._monitors
        if rows.aligned and len(due) == len(rows.arms):  # one test of all arms' block
            k = rows.k
            start = k + 1 - ((k % every) + 1)
            block = self._state_log[rows.sel, start:k + 1, 1 + self.n:]  # (R, B, n) v
            bound = self.speed_bound_rad_s[rows.sel, None, :]
            if (np.abs(block) <= bound).all() and \
                    not any(monitors[i].unstable() for i in rows.arms):  # type: ignore[union-attr]
                return set()
        return {i for i, k in due if self._check_arm(i, k)}

    def _check_arm(self, i: int, k: int) -> bool:
        """One arm's check after step k (see :meth:`_check`); True if its run ended."""
        every, dt, run = self.config.check_every, self.config.dt_s, self.runs[i]
        monitor = self._monitors[i]
        assert monitor is not None
        start = k + 1 - ((k % every) + 1)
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
        if balance.numerical:
            run.reason = (f"{reason}, with {balance.created_j:.3g} J of energy that neither the "
                          f"initial state, the motors nor the push supplied (energy scale "
                          f"{balance.scale_j:.3g} J)")
        else:
            run.thrown_off = (f"{reason}; its energy is accounted for (the motors and the push "
                              f"supplied {balance.supplied_j:.3g} J)")

    # ------------------------------------------------------------------ logs
    def ee_planned(self, arm: int) -> np.ndarray:
        """FK of arm ``arm``'s reference at every row (rows, 3) [m], computed once."""
        cached = self._ee_planned[arm]
        if cached is None:
            cached = planned_ee(self.arms[arm].robot, self.runs[arm].q_ref)
            for i, other in enumerate(self.arms):  # arms with the same plant and plan share it
                if other.robot is self.arms[arm].robot and \
                        other.trajectory is self.arms[arm].trajectory:
                    self._ee_planned[i] = cached
        return cached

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
