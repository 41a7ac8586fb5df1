r"""The outcome of one vector-environment step for many sub-environments at once.

:meth:`~rfp_sim.env.DisturbanceEnv.step_outcome` computes one sub-environment's observation,
reward, flags and info from its loop's rows; :class:`VectorOutcome` computes the same values
for a group of sub-environments at once from the batched loop's (K, rows, ·) arrays
(:class:`~rfp_sim.sim.batch.BatchBuffers`): the states' margins in one batched
:func:`~rfp_sim.polytope.compiled_margins.state_margin_arrays` call (the closed forms the
single environment evaluates state by state), the EE errors and saturation flags of every
physics step of the action period and the clipped float32 observations in one group summary
(:mod:`rfp_sim.env.group_summary`), then the failure checks, the reward terms
(:mod:`rfp_sim.env.reward`) and the infos as (G,) arrays. It serves the sub-environments whose
loop ran the whole action period without stopping; the others (a runaway, the plan's end
inside the period) take the single environment's path, which handles how their rows end.

The values are the single environment's up to rounding (the same formulas; reductions over
the same axes, some as batched products), which the vector environment's tests hold to 1e-12.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from rfp_sim.env.disturbance_env import DisturbanceEnv
from rfp_sim.env.group_summary import GroupSummary, group_rows
from rfp_sim.env.reward import total_reward
from rfp_sim.polytope.compiled_margins import state_margin_arrays
from rfp_sim.sim.batch import BatchBuffers
from rfp_sim.sim.buffers import RunBuffers


class GroupStep(NamedTuple):
    """One step of a group of G sub-environments: the flat observations before splitting
    (G, D) float32, rewards, flags (G,), and info values per key (G, ...)."""

    flat_obs: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict[str, np.ndarray]
    reward_terms: dict[str, np.ndarray]


class VectorOutcome:
    """Outcomes of sub-environments of one setting (``envs[0]``'s spaces, criteria and reward
    weights) from the batch's ``buffers``; ``runs`` are the sub-environments' rows in it, and
    their common planned EE path is ``first``'s."""

    def __init__(self, first: DisturbanceEnv, buffers: BatchBuffers,
                 runs: Sequence[RunBuffers]) -> None:
        parts, settings = first.parts, first.settings
        robot = parts.robot
        self.buffers = buffers
        self.dt_s = parts.loop.config.dt_s
        self.steps_planned = parts.loop.steps_planned
        self.duration_s = max(self.steps_planned * self.dt_s, 1e-12)
        self.bound_m = parts.criteria.max_err_ee_m
        self.tau_min, self.tau_max = robot.limits.tau_min, robot.limits.tau_max
        self.axes = list(robot.task_axes)
        self.slices = first.observer.slices  # each key's slice of the flat observation
        self.settings = settings
        self.summary = group_rows(runs, parts.ee_planned, first.observer, self.bound_m)

    def __call__(self, envs: list[DisturbanceEnv], arms: np.ndarray, k0: np.ndarray,
                 steps: int, actions: np.ndarray) -> GroupStep:
        """The step of sub-environments ``envs`` (arms ``arms`` (G,) of the batch) whose loops
        ran ``steps`` ≥ 1 physics steps from rows ``k0`` (G,) under the checked ``actions``
        (G, dim) without stopping."""
        buf, big = self.buffers, len(arms)
        k1 = k0 + steps  # (G,) the observed rows
        f_last = buf.f_ext[arms, k1 - 1]  # (G, 3) [N] a copy (fancy indexing)
        margins = state_margin_arrays(buf.jac[arms, k1][:, self.axes],
                                      buf.m_a[arms, k1] + buf.bias[arms, k1], self.tau_min,
                                      self.tau_max, f_last[:, self.axes], directional=False)
        exact, pinv = margins.margin_exact_n, margins.margin_pinv_n
        phase = np.minimum(k1 * self.dt_s / self.duration_s, 1.0)
        rows = self.summary(arms, k0, steps, phase, exact, pinv)
        clean = (rows.first_over < 0) & (rows.saturated_cells == 0)
        reasons: list[str] = [""] * big
        failed_at = np.full(big, -1, dtype=np.int64)
        for j in np.flatnonzero(~clean).tolist() if not clean.all() else []:
            failure = envs[j].monitor.update(rows.err_ee_m[j], rows.saturated_step[j])
            if failure is not None:
                reasons[j], failed_at[j] = failure.reason, failure.step
        for j in np.flatnonzero(clean).tolist():
            envs[j].monitor.update_clean(steps)
        terminated = failed_at >= 0
        truncated = ~terminated & (k1 >= self.steps_planned)
        steps_left = np.array([env.finish_step(f, bool(end)) for env, f, end in
                               zip(envs, f_last, terminated | truncated, strict=True)])
        terms = self._reward_terms(actions, rows, terminated, steps_left)
        rewards = total_reward(self.settings, terms)  # the same formula on (G,) terms
        info = {"t_s": buf.t[arms, k1] - buf.t[arms, 0], "margin_exact_n": exact,
                "margin_pinv_n": pinv, "inside_exact": margins.inside_exact,
                "saturated": rows.saturated_joint, "err_ee_m": rows.err_ee_norm_m,
                "err_joint_rad": rows.err_joint_rad, "f_ext_n": f_last,
                "diverged": np.zeros(big, dtype=bool),
                "failure_reason": np.array(reasons, dtype=object),
                "failure_step": failed_at, "saturation_share": terms["saturation"],
                "err_ee_max_m": rows.err_max_m}
        return GroupStep(rows.values, rewards, terminated, truncated, info, terms)

    def _reward_terms(self, actions: np.ndarray, rows: GroupSummary, terminated: np.ndarray,
                      steps_left: np.ndarray) -> dict[str, np.ndarray]:
        """:func:`~rfp_sim.env.reward.step_terms` of each sub-environment (G,) each."""
        total = rows.err_sum_m.copy()  # (G,)
        for j in np.flatnonzero(~np.isfinite(total)).tolist():  # NaN counts as a failure's
            total[j] = np.add.reduce(np.nan_to_num(rows.err_ee_m[j], nan=self.bound_m))
        steps, n = rows.err_ee_m.shape[1], rows.saturated_joint.shape[1]  # B >= 1
        return {"tracking": total / steps / self.bound_m,
                "saturation": rows.saturated_cells / (steps * n),
                "effort": np.einsum("gi,gi->g", actions, actions) / actions.shape[1],
                "failure": terminated.astype(float),
                "steps_forfeited": np.where(terminated, np.maximum(steps_left, 0), 0).astype(
                    float)}


def add_group_infos(infos: dict[str, Any], group: GroupStep, arms: np.ndarray,
                    num_envs: int) -> dict[str, Any]:
    """``infos`` (gymnasium's vector infos: each key an array over the sub-environments and a
    ``_key`` mask) with the group's values at ``arms``, as ``VectorEnv._add_info`` adds one
    sub-environment's info: numbers and bools in arrays of their type, strings in object
    arrays (None elsewhere), ``reward_terms`` a nested dict of the same form. A group of
    every sub-environment in order fills a new key with a copy of its values."""
    every = len(arms) == num_envs and bool(np.all(arms == np.arange(num_envs)))

    def put(target: dict[str, Any], key: str, values: np.ndarray) -> None:
        if key not in target and every:
            target[key] = values.copy()
            target[f"_{key}"] = np.ones(num_envs, dtype=np.bool_)
            return
        if key not in target:
            if values.dtype == object:
                target[key] = np.full(num_envs, None, dtype=object)
            else:
                target[key] = np.zeros((num_envs, *values.shape[1:]), dtype=values.dtype)
            target[f"_{key}"] = np.zeros(num_envs, dtype=np.bool_)
        target[key][arms] = values
        target[f"_{key}"][arms] = True

    for key, values in group.info.items():
        put(infos, key, values)
    terms = infos.setdefault("reward_terms", {})
    for key, values in group.reward_terms.items():
        put(terms, key, values)
    mask = infos.setdefault("_reward_terms", np.zeros(num_envs, dtype=np.bool_))
    mask[arms] = True
    return infos

