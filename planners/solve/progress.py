"""Solver iteration callbacks: stop on a signal, record the iterations, print progress lines.

:class:`IterationWatch` is the ``iteration_callback`` of every ``nlpsol`` the planners build
(IPOPT and ``sqpmethod``): it returns 1, which ends the solve with a user-requested stop, once
:func:`rfp_sim.process.interrupts.signal_pending` says a SIGINT or SIGTERM arrived, so that the
solve
returns and the held signal is handled in Python (see :func:`rfp_sim.planners.solve.solve`).

:class:`IterationRecorder` also keeps, per iteration, the objective and the infeasibility
(the history of the paper's Fig. 6), and :class:`ProgressPrinter` prints each as one line
(iteration, objective, infeasibility). The infeasibility is the largest violation of the
constraint rows and variable bounds at the iterate, in the NLP's own units; the objective is
the solver's cost times ``objective_factor`` (the paper's units and sign for a plan's solve).
The solvers call the callback once at the initial point and once after every iteration, so an
attempt of ``i`` iterations records ``i + 1`` rows.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import NamedTuple, TextIO

import casadi as cs
import numpy as np

from rfp_sim.process.interrupts import signal_pending


class IterationWatch(cs.Callback):
    """Called by the solver after every iteration; asks it to stop once a signal is pending."""

    def __init__(self, nx: int, ng: int) -> None:
        cs.Callback.__init__(self)
        self.nx, self.ng = nx, ng
        self.iteration = 0
        self.construct("iteration_watch", {})

    def get_n_in(self) -> int:
        return cs.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return cs.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        name = cs.nlpsol_out(i)
        if name in ("x", "lam_x"):
            return cs.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return cs.Sparsity.dense(self.ng)
        if name == "f":
            return cs.Sparsity.dense(1)
        return cs.Sparsity(0, 0)

    def on_iteration(self, values: dict[str, cs.DM]) -> None:
        """What to do with the iterate (nothing here)."""

    def eval(self, arg: Sequence[cs.DM]) -> list:
        if signal_pending():
            return [cs.DM(1)]
        names = [cs.nlpsol_out(i) for i in range(cs.nlpsol_n_out())]
        self.on_iteration(dict(zip(names, arg, strict=True)))
        self.iteration += 1
        return [cs.DM(1 if signal_pending() else 0)]


class IterationHistory(NamedTuple):
    """The recorded iterations of one solve (rows in call order, attempts concatenated)."""

    objective: tuple[float, ...]  # paper's units and sign
    infeasibility: tuple[float, ...]  # largest bound / constraint violation, NLP units
    attempt: tuple[int, ...]  # 0 for the first solver run, 1 for the SQP retry


class IterationRecorder(IterationWatch):
    """Records objective and infeasibility at every iterate (and still stops on a signal)."""

    def __init__(self, nx: int, ng: int, lbx: np.ndarray, ubx: np.ndarray, lbg: np.ndarray,
                 ubg: np.ndarray, objective_factor: float = 1.0) -> None:
        self.objective_factor = objective_factor
        self.bounds = (lbx, ubx, lbg, ubg)
        self.attempt = 0
        self.rows: list[tuple[float, float, int]] = []
        super().__init__(nx, ng)

    def new_attempt(self) -> None:
        """The solver starts again from the initial guess (the SQP retry)."""
        self.attempt += 1
        self.iteration = 0

    def on_iteration(self, values: dict[str, cs.DM]) -> None:
        x = np.asarray(values["x"]).ravel()
        g = np.asarray(values["g"]).ravel()
        lbx, ubx, lbg, ubg = self.bounds
        infeasibility = max(0.0, float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0)),
                            float(np.max(np.maximum(lbx - x, x - ubx), initial=0.0)))
        self.rows.append((float(values["f"]) * self.objective_factor, infeasibility,
                          self.attempt))

    def history(self) -> IterationHistory:
        """What was recorded so far."""
        objective, infeasibility, attempt = zip(*self.rows, strict=True) if self.rows else (
            (), (), ())
        return IterationHistory(tuple(objective), tuple(infeasibility), tuple(attempt))


class ProgressPrinter(IterationRecorder):
    """Prints ``iter  objective  infeasibility`` lines to ``stream`` (default stderr)."""

    def __init__(self, nx: int, ng: int, lbx: np.ndarray, ubx: np.ndarray, lbg: np.ndarray,
                 ubg: np.ndarray, stream: TextIO | None = None, label: str = "plan",
                 objective_factor: float = 1.0) -> None:
        self.stream = stream or sys.stderr
        self.label = label
        super().__init__(nx, ng, lbx, ubx, lbg, ubg, objective_factor)

    def on_iteration(self, values: dict[str, cs.DM]) -> None:
        super().on_iteration(values)
        objective, infeasibility, _ = self.rows[-1]
        if self.iteration == 0:
            print(f"{self.label}: {'iter':>5} {'objective':>14} {'infeasibility':>14}",
                  file=self.stream)
        print(f"{self.label}: {self.iteration:5d} {objective:14.6e} "
              f"{infeasibility:14.3e}", file=self.stream, flush=True)
