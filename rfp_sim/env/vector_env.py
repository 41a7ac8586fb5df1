"""``rfp_sim/Disturbance-v0`` as a native vector environment on the batched stepping core.

``gymnasium.make_vec("rfp_sim/Disturbance-v0", num_envs=K,
vectorization_mode="vector_entry_point", **settings)`` returns a
:class:`DisturbanceVectorEnv`: K :class:`~rfp_sim.env.DisturbanceEnv` episodes whose closed
loops are the K arms of one :class:`~rfp_sim.sim.batch.BatchLoop`, so one :meth:`step` runs
the physics of every sub-environment in lock-step (each sub-environment's loop is
:meth:`~rfp_sim.sim.ClosedLoop.arm_of` the batch); the observations, rewards and infos are
each sub-environment's own, computed as a single environment computes them. What a user of
``gymnasium.vector.SyncVectorEnv`` over K ``gymnasium.make`` environments gets, it gets here:

- ``metadata["autoreset_mode"]`` is ``NEXT_STEP``: after a sub-environment terminates or is
  truncated, the next :meth:`step` resets it (its action is ignored, its reward is 0, neither
  flag is set) and returns the new episode's first observation and its reset info;
- ``reset(seed=s)`` resets sub-environment i with seed s + i (a list gives one seed each,
  None fresh entropy); ``reset(options=...)`` passes the options to every sub-environment
  (settings that rebuild the episode's parts rebuild the batch), and
  ``options["reset_mask"]`` (a (K,) bool array) resets only those sub-environments;
- ``max_episode_steps`` (the registration's, as ``gymnasium.make`` adds a ``TimeLimit``)
  truncates an episode after that many steps, like ``TimeLimit``; None or a negative value
  does not;
- infos are gymnasium's vector infos: each key an array over the sub-environments with a
  boolean ``_key`` mask of those that set it.
"""

from __future__ import annotations

import dataclasses
from typing import Any, cast

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from rfp_sim.env.disturbance_env import DisturbanceEnv
from rfp_sim.env.vector_outcome import VectorOutcome, add_group_infos
from rfp_sim.errors import RfpSimError
from rfp_sim.sim import ClosedLoop
from rfp_sim.sim.batch import Arm, BatchLoop

_EPISODE_ONLY = ("q0", "v0")  # reset options that do not rebuild an episode's parts


def _copied(observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A copy of the batched observations (SyncVectorEnv's default ``copy=True``: a returned
    observation is not overwritten by the next step)."""
    return {key: value.copy() for key, value in observations.items()}


class DisturbanceVectorEnv(VectorEnv):
    """``num_envs`` sub-environments with the same settings on one batched loop (module
    docstring); ``max_episode_steps`` as ``gymnasium.make``'s ``TimeLimit``; other keywords
    are :class:`~rfp_sim.env.DisturbanceEnv`'s (no rendering)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}  # noqa: RUF012

    def __init__(self, num_envs: int, *, max_episode_steps: int | None = None,
                 **settings: Any) -> None:
        if int(num_envs) < 1:
            raise RfpSimError(f"num_envs must be at least 1, got {num_envs}")
        if settings.get("render_mode") is not None:
            raise RfpSimError("the vector environment does not render; use "
                              "vectorization_mode='sync' for rendered sub-environments")
        settings.pop("render_mode", None)
        self.num_envs = int(num_envs)
        self.envs = [DisturbanceEnv(**settings) for _ in range(self.num_envs)]
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**type(self).metadata, "render_fps": first.metadata["render_fps"]}
        self.render_mode = None
        self.max_episode_steps = None if max_episode_steps is None or max_episode_steps < 0 \
            else int(max_episode_steps)
        self._bind()
        self._observations = cast(dict[str, np.ndarray], create_empty_array(
            self.single_observation_space, self.num_envs))
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._ended = np.ones(self.num_envs, dtype=bool)

    def _bind(self) -> None:
        """One :class:`BatchLoop` of the sub-environments' loops; each sub-environment's
        loop becomes its arm of it."""
        loops = [env.parts.loop for env in self.envs]
        config = loops[0].config
        if any(loop.config != config for loop in loops):
            raise RfpSimError("the sub-environments' simulation settings differ")
        self.batch = BatchLoop([Arm(loop.robot, loop.trajectory, loop.controller,
                                    loop.disturbance, loop.hooks) for loop in loops], config)
        for i, env in enumerate(self.envs):
            env.parts = dataclasses.replace(env.parts, loop=ClosedLoop.arm_of(self.batch, i))
        self._steps_per_action = self.envs[0].steps_per_action
        self._outcome = VectorOutcome(self.envs[0], self.batch.buffers, self.batch.runs)

    # ------------------------------------------------------------------ episodes
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray],
                                                              dict[str, Any]]:
        """Reset every sub-environment (or those of ``options["reset_mask"]``)."""
        big = self.num_envs
        seeds = [None] * big if seed is None else \
            [seed + i for i in range(big)] if isinstance(seed, int) else list(seed)
        if len(seeds) != big:
            raise RfpSimError(f"reset(seed=...) needs {big} seeds, got {len(seeds)}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(big, dtype=bool)))
        if mask.shape != (big,) or mask.dtype != np.bool_ or not mask.any():
            raise RfpSimError(f"options['reset_mask'] must be a ({big},) bool array with a "
                              f"True value, got {mask!r}")
        rebuild = {k: v for k, v in options.items() if k not in _EPISODE_ONLY}
        if rebuild:
            if not mask.all():
                raise RfpSimError(f"options {sorted(rebuild)} rebuild the episodes; reset all "
                                  "sub-environments to change them (no reset_mask)")
            for env in self.envs:
                env.reconfigure(rebuild)
            self._bind()
        episode = {k: v for k, v in options.items() if k in _EPISODE_ONLY}
        obs: list[dict[str, np.ndarray]] = []
        infos: dict[str, Any] = {}
        for i, env in enumerate(self.envs):
            if mask[i]:
                env_obs, info = env.reset(seed=seeds[i], options=episode or None)
                infos = self._add_info(infos, info, i)
                self._elapsed[i], self._autoreset[i], self._ended[i] = 0, False, False
            else:
                env_obs = self._observation(i)
            obs.append(env_obs)
        self._observations = cast(dict[str, np.ndarray], concatenate(
            self.single_observation_space, obs, self._observations))
        return _copied(self._observations), infos

    def _observation(self, i: int) -> dict[str, np.ndarray]:
        """Sub-environment i's last observation, from the batched array."""
        return {key: value[i] for key, value in self._observations.items()}

    def step(self, actions: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray,
                                                np.ndarray, np.ndarray, dict[str, Any]]:
        """One action period of every sub-environment; the ones that ended on the previous
        step are reset instead (NEXT_STEP autoreset). The sub-environments whose loop ran the
        whole period get their outcome in one batched pass (:mod:`rfp_sim.env.vector_outcome`),
        the others (stopped, at the plan's end) each its own."""
        big = self.num_envs
        actions = np.asarray(actions)
        if actions.shape[0] != big:
            raise RfpSimError(f"step() needs {big} actions, got an array of shape "
                              f"{actions.shape}")
        if np.any(self._ended & ~self._autoreset):
            raise RfpSimError("call reset() before step()")
        stepping = ~self._autoreset
        moving = np.flatnonzero(stepping)
        checked = self._checked(actions, moving)  # (K, dim), rows of `moving` set, others 0
        action_map = self.envs[0].action_map  # the settings of every sub-environment
        forces, torques = action_map.force_world(checked), action_map.torque(checked)
        k0 = np.array([run.k for run in self.batch.runs])
        ran = self.batch.step(self._steps_per_action, forces, torques, arms=stepping) \
            if moving.size else np.zeros(big, dtype=np.int64)
        whole = np.array([ran[i] == self._steps_per_action and not run.stopped
                          for i, run in enumerate(self.batch.runs)]) & stepping
        group = np.flatnonzero(whole)
        rewards = np.zeros(big)
        terminated, truncated = np.zeros(big, dtype=bool), np.zeros(big, dtype=bool)
        infos: dict[str, Any] = {}
        slices = self._outcome.slices
        observations = {key: value.copy() for key, value in self._observations.items()} \
            if group.size < big else {}
        if group.size:
            outcome = self._outcome([self.envs[i] for i in group.tolist()], group, k0[group],
                                    self._steps_per_action, checked[group])
            rewards[group] = outcome.rewards
            terminated[group], truncated[group] = outcome.terminated, outcome.truncated
            if group.size == big:  # every sub-environment, in order: views of its rows
                observations = {key: outcome.flat_obs[:, slices[key]]
                                for key in self._observations}
            else:
                for key, value in observations.items():
                    value[group] = outcome.flat_obs[:, slices[key]]
            infos = add_group_infos(infos, outcome, group, big)
        for i in np.flatnonzero(~whole).tolist():
            env = self.envs[i]
            if stepping[i]:
                env_obs, reward, term, trunc, info = env.step_outcome(checked[i], int(k0[i]))
                rewards[i], terminated[i], truncated[i] = reward, term, trunc
            else:
                env_obs, info = env.reset()
            for key, value in observations.items():
                value[i] = env_obs[key]
            infos = self._add_info(infos, info, i)
        self._elapsed[stepping] += 1
        self._elapsed[~stepping] = 0
        if self.max_episode_steps is not None:  # as gymnasium's TimeLimit
            truncated |= stepping & (self._elapsed >= self.max_episode_steps)
        self._ended = np.where(stepping, terminated | truncated, False)
        self._autoreset = terminated | truncated
        self._observations = observations
        return _copied(observations), rewards, terminated, truncated, infos

    def _checked(self, actions: np.ndarray, moving: np.ndarray) -> np.ndarray:
        """The actions of the sub-environments in ``moving`` as float64 (K, dim), clipped to
        [−1, 1] (other rows are zero: an autoreset ignores its action); a wrong shape or a
        non-finite entry is the single environment's :class:`~rfp_sim.env.reward.ActionError`."""
        checked = np.zeros((self.num_envs, self.envs[0].action_map.scale.shape[0]))
        a = np.asarray(actions[moving], dtype=float)
        if a.shape[1:] != checked.shape[1:] or not np.isfinite(a).all():
            for i in moving.tolist():  # the sub-environment's own error
                checked[i] = self.envs[i].action_map.checked(actions[i])
            return checked
        checked[moving] = np.minimum(np.maximum(a, -1.0), 1.0)
        return checked

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()

