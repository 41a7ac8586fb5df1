"""The summary table a scenario prints: metrics as rows, runs as columns."""

from __future__ import annotations

from collections.abc import Mapping

from rfp_sim.sim import RunSummary


def _cell(value: object) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def summary_rows(s: RunSummary) -> list[tuple[str, object]]:
    """(label with unit, value) of each printed metric of one run."""
    rows: list[tuple[str, object]] = [
        ("steps completed", f"{s.steps_completed}/{s.steps_planned}"),
        ("diverged", s.diverged),
        ("stopped by a runaway", s.thrown_off),  # the verdict line says if it left its path
        ("max joint error [rad]", s.max_err_joint_rad),
        ("RMS joint error [rad]", s.rms_err_joint_rad),
        ("max EE error [mm]", None if s.max_err_ee_m is None else 1e3 * s.max_err_ee_m),
        ("RMS EE error [mm]", None if s.rms_err_ee_m is None else 1e3 * s.rms_err_ee_m),
    ]
    rows += [(f"saturated % joint {i + 1}", pct)
             for i, pct in enumerate(s.saturated_pct_per_joint)]
    rows += [("min margin exact [N]", s.min_margin_exact_n),
             ("min margin pinv [N]", s.min_margin_pinv_n),
             ("max |f_ext| [N]", s.max_f_ext_n),
             ("impulse [N s]", s.impulse_ns),
             ("time outside exact set [s]", s.time_outside_exact_s),
             ("peak |τ_cmd| / limit", _peak_cell(s.peak_tau_cmd_ratio)),
             ("peak |τ_applied| / limit", _peak_cell(s.peak_tau_applied_ratio))]
    return rows


def _peak_cell(ratios: list[float] | None) -> str | None:
    """The largest per-joint ratio and its joint (1-based), e.g. ``1.31 (j1)``."""
    if not ratios:
        return None
    joint = max(range(len(ratios)), key=ratios.__getitem__)
    return f"{ratios[joint]:.3g} (j{joint + 1})"


def format_table(summaries: Mapping[str, RunSummary]) -> str:
    """Metrics as rows, runs as columns."""
    names = list(summaries)
    rows = {name: summary_rows(s) for name, s in summaries.items()}
    labels = [label for label, _ in rows[names[0]]]
    width = max(len(x) for x in labels)
    cols = [max(12, len(n)) for n in names]
    lines = [" " * width + "  " + "  ".join(f"{n:>{c}}" for n, c in zip(names, cols, strict=True))]
    for i, label in enumerate(labels):
        cells = "  ".join(f"{_cell(rows[n][i][1]):>{c}}" for n, c in zip(names, cols, strict=True))
        lines.append(f"{label:<{width}}  {cells}")
    return "\n".join(lines)
