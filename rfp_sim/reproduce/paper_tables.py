"""The paper's published numbers for §7.1 and §7.4, typed in from its Tables 1–4.

Source: Ferrolho, Merkt, Tiseo, Vijayakumar, *Residual force polytope: admissible task-space
forces of dynamic trajectories*, RAS 2021. Knitro (interior point and active set), finite-
difference objective gradients and an L-BFGS Hessian (10 pairs), KUKA LWR, N = 10, on an
Intel i7-6700K at 4.0 GHz, single thread. Keys: payload [kg], solver (``ipopt`` stands for
the paper's interior point, ``sqp`` for its active set), objective.
"""

from __future__ import annotations

from typing import NamedTuple, TypeVar


class MeanStd(NamedTuple):
    mean: float
    std: float


PAPER_OBJECTIVES = ("gA", "gB", "gC", "gD", "gE", "gF")


T = TypeVar("T")


def _rows(values: dict[tuple[float, str], tuple[T, ...]]) -> dict[tuple[float, str, str], T]:
    return {(kg, solver, objective): value for (kg, solver), row in values.items()
            for objective, value in zip(PAPER_OBJECTIVES, row, strict=True)}


#: Table 1: convergence time [s], mean ± std of 4 samples.
TABLE1_SOLVE_S = _rows({
    (0.0, "ipopt"): (MeanStd(0.07, 0.01), MeanStd(0.08, 0.01), MeanStd(0.11, 0.01),
                     MeanStd(150.46, 0.28), MeanStd(261.66, 3.42), MeanStd(384.28, 0.61)),
    (0.0, "sqp"): (MeanStd(64.50, 0.85), MeanStd(22.51, 0.31), MeanStd(18.21, 0.21),
                   MeanStd(590.44, 5.27), MeanStd(3698.82, 9.99), MeanStd(14354.95, 88.38)),
    (2.0, "ipopt"): (MeanStd(0.82, 0.02), MeanStd(0.24, 0.01), MeanStd(0.11, 0.01),
                     MeanStd(1529.20, 2.97), MeanStd(1120.90, 1.71), MeanStd(512.91, 1.10)),
    (2.0, "sqp"): (MeanStd(14.44, 0.32), MeanStd(25.87, 0.47), MeanStd(20.99, 0.54),
                   MeanStd(2177.93, 40.91), MeanStd(8195.97, 184.67), MeanStd(19902.78, 369.43)),
})

#: Table 2, left half: number of function evaluations.
TABLE2_FUNCTION_EVALS = _rows({
    (0.0, "ipopt"): (509, 484, 1734, 571, 952, 953),
    (0.0, "sqp"): (34629, 4084, 11066, 2285, 15041, 34909),
    (2.0, "ipopt"): (9399, 8686, 542, 1594, 25217, 1104),
    (2.0, "sqp"): (787, 4829, 9992, 8470, 32655, 45864),
})

#: Table 2, right half: number of gradient evaluations.
TABLE2_GRADIENT_EVALS = _rows({
    (0.0, "ipopt"): (21, 20, 64, 21, 19, 19),
    (0.0, "sqp"): (1192, 144, 341, 73, 272, 637),
    (2.0, "ipopt"): (391, 361, 20, 59, 504, 22),
    (2.0, "sqp"): (30, 156, 306, 256, 587, 825),
})

#: Table 3: time to evaluate each objective once [ms], mean ± std of 10 samples.
TABLE3_OBJECTIVE_MS = {
    "gA": MeanStd(0.007, 0.029), "gB": MeanStd(0.012, 0.002), "gC": MeanStd(0.023, 0.096),
    "gD": MeanStd(85.004, 10.342), "gE": MeanStd(72.565, 7.209),
    "gF": MeanStd(102.036, 9.069),
}

#: Table 4: time of the computational-geometry operations [µs], mean ± std.
TABLE4_OPERATION_US = {
    "force polytope": MeanStd(22.0, 124.0),
    "residual force polytope": MeanStd(24.0, 146.0),
    "largest inscribed ball": MeanStd(7354.0, 2405.0),
    "polytope intersection": MeanStd(7081.0, 2049.0),
    "polytope volume": MeanStd(6312.0, 1923.0),
}
