"""``rfp_sim/Disturbance-v0``: one episode is one trajectory tracked by the controller.

Each :meth:`DisturbanceEnv.step` runs ``action_period_s`` of the closed loop
(:class:`~rfp_sim.sim.ClosedLoop`, the same loop as :func:`~rfp_sim.sim.simulate`) with the
action held: an EE force or a residual joint torque (:mod:`rfp_sim.env.reward`), on top of the
scripted disturbance. Observations: :mod:`rfp_sim.env.observation`.

- **Termination** at the first failure (``info["failure_reason"]`` says which; the step that
  detects it runs its whole action period unless the simulation stopped): the EE tracking error
  above ``max_err_ee_m`` or a joint saturated for ``max_saturated_s`` in a row
  (:class:`~rfp_sim.sim.failure.FailureCriteria`); a joint faster than the loop's speed bound
  (``parts.loop.speed_bound_rad_s``: 10 × its v_max), which stops the simulation: ``"arm
  thrown off its path: ..."``, a physical outcome; or a numerical divergence (NaN, a state
  MuJoCo rejects): ``"diverged: ..."`` and ``info["diverged"]`` True. **Truncation** at the
  trajectory's end (:attr:`DisturbanceEnv.horizon_steps`).
- **Seeding**: ``reset(seed=s)`` seeds ``np_random``; each reset draws the scripted
  disturbance's seed from it, so the same seed gives the same episode and successive resets
  give new random pushes.
- ``reset(options=...)`` takes any :class:`~rfp_sim.env.settings.EpisodeSettings` field (the
  trajectory, objective, payload, controller gains, disturbance, ...) for this and later
  episodes, and ``q0`` / ``v0`` for this episode's initial state; the spaces must not change.
- ``metadata["render_fps"]`` is 1 / ``action_period_s``. ``record_dir`` writes a Rerun
  recording ``episode_<n>.rrd`` of each finished episode (the folder is checked when the
  environment is made; a failed write is an :class:`~rfp_sim.process.files.OutputError`).
- Vectorised: ``gymnasium.make_vec("rfp_sim/Disturbance-v0", num_envs, vectorization_mode=
  "sync" | "async" | "vector_entry_point", ...)``; ``"vector_entry_point"`` is
  :class:`~rfp_sim.env.vector_env.DisturbanceVectorEnv`, the sub-envs' loops as the arms of
  one batched loop. Gymnasium's default autoreset is ``NEXT_STEP``: after a sub-env
  terminates or truncates, the *next* ``step`` resets it (that call's action is ignored and
  its reward is 0) and returns the first observation of the new episode.

Rerun is imported when an episode is recorded, not with the environment.
"""

from __future__ import annotations

import math
import os
from typing import Any

import gymnasium
import numpy as np

from rfp_sim.env.observation import CurrentMargins, Observer, observation_space
from rfp_sim.env.render import FrameRenderer, Viewer
from rfp_sim.env.reward import ActionMap, step_terms, total_reward
from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.env.setup import build
from rfp_sim.env.step_summary import CompiledStepRows, NumpyStepRows, StepSummary, step_rows
from rfp_sim.errors import RfpSimError
from rfp_sim.polytope.state_balls import StateBall
from rfp_sim.process.files import check_output_folder
from rfp_sim.sim.failure import FailureMonitor, stopped_failure

_SEED_HIGH = 2**63 - 1
_EPISODE_ONLY = ("q0", "v0")


class DisturbanceEnv(gymnasium.Env[dict[str, Any], np.ndarray]):
    """Keywords: ``render_mode``, ``record_dir``, ``width``/``height`` of rendered frames, and
    any :class:`~rfp_sim.env.settings.EpisodeSettings` field (see the module docstring)."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}  # noqa: RUF012

    def __init__(self, render_mode: str | None = None, *,
                 record_dir: str | os.PathLike[str] | None = None, width: int = 480,
                 height: int = 360, **settings: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise RfpSimError(f"unknown render_mode {render_mode!r}; valid modes: None, "
                              f"{', '.join(self.metadata['render_modes'])}")
        self.render_mode = render_mode
        # checked now, not when the first episode ends: a file or an unwritable folder
        self.record_dir = None if record_dir is None else \
            check_output_folder("record_dir", record_dir)
        self._size = (int(width), int(height))
        self._frames: FrameRenderer | None = None
        self._viewer: Viewer | None = None
        self._episodes = 0
        self._monitor: FailureMonitor | None = None
        self._ended = True
        self._steps = 0
        self._configure(EpisodeSettings().replace(**settings))

    def _configure(self, settings: EpisodeSettings) -> None:
        parts = build(settings)
        actions = ActionMap(settings, parts.robot, parts.trajectory.q[0])
        obs_space = observation_space(parts.robot, parts.loop.speed_bound_rad_s)
        if hasattr(self, "parts") and (actions.space != self.action_space
                                       or obs_space != self.observation_space):
            raise RfpSimError("reset options must keep the observation and action spaces "
                              "(same robot and action mode); make a new environment instead")
        self.settings, self.parts, self._actions = settings, parts, actions
        self.action_space = actions.space
        self.observation_space = obs_space
        self._observer = Observer(obs_space)
        self._margins = CurrentMargins(parts.robot)
        self._rows: NumpyStepRows | CompiledStepRows | None = None  # bound to a run's rows
        self._steps_per_action = settings.control_steps_per_action * \
            parts.loop.config.control_every
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / settings.action_period_s}

    def reconfigure(self, options: dict[str, Any]) -> None:
        """Take ``options`` (:class:`~rfp_sim.env.settings.EpisodeSettings` fields) for the
        next episodes, as ``reset(options=...)`` does, without resetting."""
        self._configure(self.settings.replace(**options))

    @property
    def steps_per_action(self) -> int:
        """Physics steps one :meth:`step` runs (``action_period_s`` / ``dt_s``)."""
        return self._steps_per_action

    @property
    def observer(self) -> Observer:
        """How this environment builds its observations (their bounds and flat layout)."""
        return self._observer

    @property
    def action_map(self) -> ActionMap:
        """How this environment's actions become forces or torques."""
        return self._actions

    @property
    def horizon_steps(self) -> int:
        """Steps from the start to the plan's end, where an episode is truncated."""
        return math.ceil(self.parts.loop.steps_planned / self._steps_per_action)

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        state = {k: options.pop(k) for k in _EPISODE_ONLY if k in options}
        if options:
            self._configure(self.settings.replace(**options))
        loop = self.parts.loop
        loop.reset(int(self.np_random.integers(_SEED_HIGH)), **state)
        self._monitor = FailureMonitor(self.parts.criteria, loop.config.dt_s)
        self._ended = False
        self._steps = 0  # environment steps of this episode
        self._f_last = np.zeros(3)
        f_zero = np.zeros(3)
        summary, margins = self._summary(0, 0, 0, f_zero)
        obs, info = self._observation(summary, margins, 0, f_zero, False)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: np.ndarray
             ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        a, force, torque = self.action_loads(action)
        k0 = self.parts.loop.k
        self.parts.loop.step(force, torque, steps=self._steps_per_action)
        return self.step_outcome(a, k0)

    def action_loads(self, action: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """The checked ``action`` and what it applies over the next action period: the extra
        EE force (3,) [N, world] and joint torque (n,) [N·m] (None where the mode has none).
        With :meth:`step_outcome`, a step whose physics runs elsewhere (a vector
        environment steps all its sub-environments' arms at once)."""
        if self._ended or self._monitor is None:
            raise RfpSimError("the episode has ended; call reset() before step()")
        a = self._actions.checked(action)
        return a, self._actions.force_world(a), self._actions.torque(a)

    def step_outcome(self, a: np.ndarray, k0: int
                     ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """:meth:`step`'s result once the loop ran the action ``a`` from row ``k0``."""
        loop, run = self.parts.loop, self.parts.loop.current()
        k1, stopped = run.k, run.stopped
        row = k1 if not stopped else max(k1 - 1, 0)
        f_last = run.f_ext[k1 - 1].copy() if k1 > k0 else np.zeros(3)
        summary, margins = self._summary(k0, k1, row, f_last)
        assert self._monitor is not None  # action_loads checked it
        if summary.first_over < 0 and summary.saturated_cells == 0:
            self._monitor.update_clean(k1 - k0)
            failure = None
        else:
            failure = self._monitor.update(summary.err_ee_m, summary.saturated_step)
        if failure is None and stopped:
            failure = stopped_failure(k1, run.reason, run.thrown_off)
        terminated = failure is not None
        truncated = not terminated and k1 >= loop.steps_planned
        obs, info = self._observation(summary, margins, row, f_last, run.diverged)
        steps_left = self.finish_step(f_last, terminated or truncated)
        terms = step_terms(self.settings, a, summary.err_ee_m, summary.err_sum_m,
                           summary.saturated_cells, summary.cells, terminated, steps_left)
        info.update(reward_terms=terms, failure_reason=failure.reason if failure else "",
                    failure_step=failure.step if failure else -1,
                    saturation_share=terms["saturation"], err_ee_max_m=summary.err_max_m)
        if self.render_mode == "human":
            self.render()
        return obs, total_reward(self.settings, terms), terminated, truncated, info

    @property
    def monitor(self) -> FailureMonitor:
        """The failure monitor of the current episode (set by :meth:`reset`)."""
        if self._monitor is None:
            raise RfpSimError("the environment has not been reset; call reset() first")
        return self._monitor

    def finish_step(self, f_last: np.ndarray, ended: bool) -> int:
        """Count a step whose last physics step applied ``f_last`` (3,) [N] (rendered with the
        next frame); if the episode ``ended``, close it (and write its recording). Returns
        the environment steps left to the plan's end after this one."""
        self._f_last = f_last
        self._steps += 1
        if ended:
            self._ended = True
            self._record()
        return self.horizon_steps - self._steps

    def _summary(self, k0: int, k1: int, row: int, f_last: np.ndarray
                 ) -> tuple[StepSummary, StateBall]:
        """The rows ``k0:k1`` and the observation at ``row`` (:mod:`rfp_sim.env.step_summary`)
        with the state's margins under ``f_last`` (3,) [N], row k1 − 1's force (zero when
        k1 = k0), which the observation holds."""
        parts = self.parts
        loop, run = parts.loop, parts.loop.current()
        rows = self._rows
        if rows is None or rows.run is not run or rows.ee_planned is not parts.ee_planned:
            rows = self._rows = step_rows(run, parts.ee_planned, self._observer,
                                          parts.criteria.max_err_ee_m)
        margins = self._margins(loop, row, f_last)
        phase = min(row * loop.config.dt_s / max(loop.steps_planned * loop.config.dt_s, 1e-12),
                    1.0)
        return rows(k0, k1, row, phase, margins[0], margins[1]), margins

    def _observation(self, summary: StepSummary, margins: StateBall, row: int,
                     f_last: np.ndarray, diverged: bool
                     ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Observation and info of the state at ``row``."""
        run = self.parts.loop.current()
        info = {"t_s": float(run.t[row] - run.t[0]), "margin_exact_n": margins[0],
                "margin_pinv_n": margins[1], "inside_exact": margins[2],
                "saturated": summary.saturated_joint.copy(),
                "err_ee_m": summary.err_ee_norm_m, "err_joint_rad": summary.err_joint_rad,
                "f_ext_n": f_last.copy(), "diverged": diverged}
        return self._observer.split(summary.values), info

    def _record(self) -> None:
        self._episodes += 1
        if self.record_dir is None:
            return
        from rfp_sim.recording import RunRecord, write_recording

        name = f"episode_{self._episodes:05d}"  # the folder is made by the write
        write_recording(self.record_dir / f"{name}.rrd", self.parts.robot,
                        [RunRecord(name, self.parts.loop.log(), self.parts.trajectory)])

    # ------------------------------------------------------------------ pictures
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode does nothing; make the env "
                                  "with render_mode='rgb_array' or 'human'")
            return None
        loop = self.parts.loop
        if self.render_mode == "human":
            if self._viewer is None:
                self._viewer = Viewer(loop.model, loop.data)
            self._viewer.render()
            return None
        if self._frames is None:
            self._frames = FrameRenderer(loop.model, *self._size)
        run = loop.current()
        return self._frames.render(loop.data, run.ee[min(loop.k, run.observed)], self._f_last)

    def close(self) -> None:
        for handle in (self._frames, self._viewer):
            if handle is not None:
                handle.close()
        self._frames = self._viewer = None
