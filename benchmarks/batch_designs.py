r"""Design prototype: K closed loops on MuJoCo's threaded ``mujoco.batch.Batch`` instead of one
``mj_step1``/``mj_step2`` pair per arm (the throughput issue's "MuJoCo's threaded batch APIs").

The prototype runs the same physics step as :class:`~rfp_sim.sim.batch.BatchLoop` — the same
controllers (:func:`~rfp_sim.sim.arm_controllers.arm_controllers`: one Pinocchio RNEA per arm),
the same reference rows and pushes, the clip into ``ctrl``, the push :math:`J_{site}^T f` into
``qfrc_applied``, and with margins the rows' J, M(q) a_ref and h(q, v) — but steps all arms in
one ``Batch.step(stage=mjSTAGE_VEL)`` call: a persistent batch runs ``mj_step2`` of the current
row and the position/velocity stages of the next, so one call does what the loop's per-arm
``mj_step2`` + ``mj_step1`` do. What the loop reads from MuJoCo it takes from bound (K, ·)
fields instead of per-arm calls:

- J of the site, column j :math:`a_j \times (p_{site} - p_j)` from ``xaxis``, ``xanchor`` and
  ``site_xpos`` (hinge joints, one dof each);
- M(q) a_ref from the sparse ``M`` scattered to (K, n, n) by the model's ``M_rowadr``,
  ``M_colind``; h from ``qfrc_bias``.

A third variant (``law="mujoco"``) also replaces the controller's per-arm RNEA by
:math:`\tau = M(q)\,a_{cmd} + h(q, v)` from those same (K, ·) fields, one product over K: the
same law where the controller's model is the plant's own and the joints have no armature
(MuJoCo's M then is the rigid-body mass matrix), as for the benchmark's robot.

It prints, as JSON: per arm-step CPU time (``time.process_time``) and wall time of bare
``mj_step``, of ``BatchLoop`` and of the prototype on 1 and 2 threads (best of ``--rounds``
interleaved rounds, load average before and after), and the prototype's largest joint-angle
difference from ``BatchLoop`` over the run [rad] (the two must describe the same motion).
It is a measurement, not a second loop of the library: hooks, per-arm subsets, divergence
checks and logs beyond [t, q, v] and the margin columns are left out.

    python benchmarks/batch_designs.py [--arms 16] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable

import mujoco
import numpy as np
from mujoco import batch as mj_batch
from one_arm_loop import min_jerk_plan
from timing import interleaved_cpu

from rfp_sim.controllers import default_controller
from rfp_sim.disturbance.profiles import Impulse
from rfp_sim.model.compose import DEFAULT_ROBOT
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim.arm_controllers import arm_controllers
from rfp_sim.sim.batch import Arm, BatchLoop

STEPS = 1000
VEL = int(mujoco.mjtStage.mjSTAGE_VEL)


class BatchPrototype:
    """K arms of one robot and plan on a persistent ``mujoco.batch.Batch`` (module docstring)."""

    def __init__(self, robot: Robot, reference: BatchLoop, nthread: int,
                 law: str = "pinocchio") -> None:
        model, n, k = robot.mj_model, robot.nq, reference.num_arms
        if not (model.nu == n and model.njnt == n and np.all(model.jnt_type == 3)
                and np.all(model.actuator_gear[:, 0] == 1.0)):
            raise SystemExit("the prototype needs n hinge joints driven directly")
        self.robot, self.n, self.k = robot, n, k
        self.batch = mj_batch.Batch(model, k, nthread=nthread, persistent=True)
        b = self.batch
        self.qpos, self.qvel, self.time = b.bind("qpos"), b.bind("qvel"), b.bind("time")
        self.ctrl, self.qfrc = b.bind("ctrl"), b.bind("qfrc_applied")
        self.xaxis, self.xanchor = b.bind("xaxis"), b.bind("xanchor")
        self.site_xpos, self.bias, self.mass = b.bind("site_xpos"), b.bind("qfrc_bias"), \
            b.bind("M")
        rows = [reference.run(i) for i in range(k)]
        self.q_ref = np.stack([r.q_ref for r in rows])  # (K, rows, n)
        self.v_ctrl = np.stack([r.v_ctrl for r in rows])
        self.a_ref = np.stack([r.a_ref for r in rows])
        self.f_ext = np.stack([r.f_ext for r in rows])  # (K, rows, 3) [N]
        self.lo = np.stack([a.controller.saturation.tau_min for a in reference.arms])
        self.hi = np.stack([a.controller.saturation.tau_max for a in reference.arms])
        self.controllers = [default_controller(robot) for _ in range(k)]
        self.laws = arm_controllers(self.controllers)
        self.state, self.ref, self.tau = np.zeros((k, 2, n)), np.zeros((k, 3, n)), \
            np.zeros((k, n))
        self.laws.bind(self.state, self.ref, self.tau)
        self.law = law
        self.gains = np.zeros((k, 3, n))  # [K_p, K_d, K_i Δt] per arm (law "mujoco")
        self.error_sum = np.zeros((k, n))
        adr = np.concatenate([np.arange(model.M_rowadr[i], model.M_rowadr[i]
                                        + model.M_rownnz[i]) for i in range(n)])
        self.m_rows = np.repeat(np.arange(n), model.M_rownnz)
        self.m_cols, self.m_adr = model.M_colind[adr], adr
        self.site = robot.mj_site_id
        self.log = np.zeros((k, STEPS + 1, 1 + 2 * n))  # [t, q, v] per row
        self.m_a, self.h, self.jac = np.zeros((k, STEPS + 1, n)), np.zeros((k, STEPS + 1, n)), \
            np.zeros((k, STEPS + 1, 3, n))
        self.q0, self.v0 = reference.arms[0].trajectory.q[0], reference.arms[0].trajectory.v[0]

    def reset(self) -> None:
        self.batch.reset()
        self.qpos[:] = self.q0
        self.qvel[:] = self.v0
        self.batch.forward(stage=VEL)
        for i, c in enumerate(self.controllers):
            c.reset(1e-3)
            self.laws.reset(i)
            kp, kd, ki_dt = c.feedback_gains()
            self.gains[i] = kp, kd, 0.0 if ki_dt is None else ki_dt
        self.error_sum[:] = 0.0

    def run(self, margins: bool = True) -> None:
        """STEPS physics steps of every arm (the order of the loop's step: module docstring)."""
        n, k = self.n, self.k
        state, ref, tau, log = self.state, self.ref, self.tau, self.log
        qpos, qvel, clock, ctrl, qfrc = self.qpos, self.qvel, self.time, self.ctrl, self.qfrc
        xaxis, xanchor, site_xpos, site = self.xaxis, self.xanchor, self.site_xpos, self.site
        dense = np.zeros((k, n, n))
        rows_i, cols_i, adr = self.m_rows, self.m_cols, self.m_adr
        step, command, everyone = self.batch.step, self.laws.command, list(range(k))
        mujoco_law = self.law == "mujoco"
        kp, kd, ki_dt, error_sum = self.gains[:, 0], self.gains[:, 1], self.gains[:, 2], \
            self.error_sum
        for j in range(STEPS + 1):
            log[:, j, 0] = clock
            log[:, j, 1:1 + n] = qpos
            log[:, j, 1 + n:] = qvel
            jac = np.cross(xaxis, site_xpos[:, site, None, :] - xanchor)  # (K, n, 3)
            if margins or mujoco_law:
                dense[:, rows_i, cols_i] = self.mass[:, adr]
                dense[:, cols_i, rows_i] = self.mass[:, adr]
            if margins:
                self.jac[:, j] = jac.transpose(0, 2, 1)
                np.einsum("kij,kj->ki", dense, self.a_ref[:, j], out=self.m_a[:, j])
                self.h[:, j] = self.bias
            if j == STEPS:
                break
            if mujoco_law:  # τ = M(q) a_cmd + h(q, v), a_cmd in the law's order of terms
                e = self.q_ref[:, j] - qpos
                error_sum += e
                a_cmd = kp * e + kd * (self.v_ctrl[:, j] - qvel)
                a_cmd += ki_dt * error_sum
                a_cmd += self.a_ref[:, j]
                np.einsum("kij,kj->ki", dense, a_cmd, out=tau)
                tau += self.bias
            else:
                state[:, 0], state[:, 1] = qpos, qvel
                ref[:, 0], ref[:, 1], ref[:, 2] = self.q_ref[:, j], self.v_ctrl[:, j], \
                    self.a_ref[:, j]
                command(everyone)
            np.minimum(np.maximum(tau, self.lo), self.hi, out=ctrl)
            np.einsum("kjc,kc->kj", jac, self.f_ext[:, j], out=qfrc)
            step(stage=VEL)


def measure(robot: Robot, traj: Trajectory, arms: int, rounds: int) -> dict[str, object]:
    model = robot.mj_model
    pushes = [Impulse(360.0 * i / arms, 100.0 + 100.0 * i / arms) for i in range(arms)]
    loop = BatchLoop([Arm(robot, traj, default_controller(robot), push) for push in pushes])
    loop.reset()
    loop.step(STEPS)
    q_loop = np.stack([loop.run(i).q[:STEPS + 1] for i in range(arms)])
    m_a_loop = np.stack([loop.run(i).m_a[:STEPS + 1] for i in range(arms)])
    jac_loop = np.stack([loop.run(i).jac[:STEPS + 1] for i in range(arms)])
    protos = {"1_thread": BatchPrototype(robot, loop, 1),
              "2_threads": BatchPrototype(robot, loop, 2),
              "1_thread_mujoco_law": BatchPrototype(robot, loop, 1, law="mujoco")}
    agreement = {}
    for t, proto in protos.items():
        proto.reset()
        proto.run()
        agreement[t] = {
            "max_abs_q_difference_rad": float(np.abs(proto.log[:, :, 1:1 + robot.nq]
                                                     - q_loop).max()),
            "max_abs_m_a_difference_nm": float(np.abs(proto.m_a - m_a_loop).max()),
            "max_abs_jac_difference_m": float(np.abs(proto.jac - jac_loop).max())}

    def bare() -> None:
        data = mujoco.MjData(model)
        data.qpos[:] = traj.q[0]
        for _ in range(STEPS):
            mujoco.mj_step(model, data)

    def loop_run() -> None:
        loop.reset()
        loop.step(STEPS)

    def proto_run(t: str) -> Callable[[], None]:
        def run() -> None:
            protos[t].reset()
            protos[t].run()
        return run

    fns = {"bare_mj_step": bare, f"batchloop_k{arms}": loop_run,
           **{f"mujoco_batch_k{arms}_{t}": proto_run(t) for t in protos}}
    per_call = {name: STEPS * (1 if name == "bare_mj_step" else arms) for name in fns}
    load_before = os.getloadavg()
    best = interleaved_cpu(fns, rounds)
    base_cpu = best["bare_mj_step"]["cpu_s"] / STEPS
    base_wall = best["bare_mj_step"]["wall_s"] / STEPS
    rows = {name: {"cpu_us_per_arm_step": 1e6 * r["cpu_s"] / per_call[name],
                   "wall_us_per_arm_step": 1e6 * r["wall_s"] / per_call[name],
                   "cpu_vs_bare_mj_step": r["cpu_s"] / per_call[name] / base_cpu,
                   "wall_vs_bare_mj_step": r["wall_s"] / per_call[name] / base_wall}
            for name, r in best.items()}
    return {"arms": arms, "rounds": rounds, "steps": STEPS, "margin_rows": True,
            "load_average_before": load_before, "load_average_after": os.getloadavg(),
            "per_arm_step": rows, "agreement_with_batchloop": agreement,
            "notes": "margins' J, M a_ref and h at every row in both; the paper's impulse on "
                     "every arm; CPU time sums all threads, wall time is what a caller waits"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=int, default=16)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    if args.arms < 1 or args.rounds < 1:
        parser.error("--arms and --rounds must be >= 1")
    robot = Robot.load(DEFAULT_ROBOT)
    print(json.dumps(measure(robot, min_jerk_plan(robot), args.arms, args.rounds), indent=2))


if __name__ == "__main__":
    main()
