"""``numbers.json`` and ``numbers.md``: the paper's quoted numbers beside ours.

Per system: δ (analytic, and sampled from the run's radii with a bootstrap error), and
where the analyses give them β (power-law exponent of ⟨Δr²_NA⟩ vs R; the paper quotes
it at α = 10), R* (zero of the quadratic fit of ⟨A₂,far⟩ vs R) and the fraction of disks
above R* (sampled from the run, and from the distribution). Every measured number is
``{"value", "uncertainty", "resolved", "reason"}``: ``resolved`` is False, with the
reason, when the run's statistics cannot state it — no zero crossing inside the data, an
undefined error, or a value within two standard errors of zero (β) or an R* whose error
exceeds a quarter of the fitted radius range — and the value is still reported.

The paper's values: δ from DESIGN's table (the paper quotes 0.20–0.50 and 0.17),
β = −0.18 and R* ≈ 1.7 at α = 10, and a fraction above R* "from 39 % to 9 % from our
narrowest to broadest" distributions, read here as α = 2 → 39 % and α = 10 → 9 %.
"""

from __future__ import annotations

import math

PAPER = {
    "delta": {"alpha2": 0.199, "alpha3": 0.311, "alpha4": 0.385, "alpha5": 0.433, "alpha10": 0.498,
              "bidisperse": 0.167},
    "beta": {"alpha10": -0.18},
    "r_star": {"alpha10": 1.7},
    "fraction_above": {"alpha2": 0.39, "alpha10": 0.09},
}


def measured(value, uncertainty, reason: str | None = None) -> dict:
    """A measured number; NaN/None become None and unresolved (with ``reason``)."""
    value = _finite(value)
    uncertainty = _finite(uncertainty)
    if value is None:
        return dict(value=None, uncertainty=uncertainty, resolved=False, reason=reason or "not measurable")
    if uncertainty is None:
        return dict(value=value, uncertainty=None, resolved=False, reason=reason or "no statistical error")
    return dict(value=value, uncertainty=uncertainty, resolved=reason is None, reason=reason)


def _finite(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def fmt(m: dict | None, digits: int = 3, percent: bool = False) -> str:
    """``value ± error`` (or ``unresolved``) for the Markdown table."""
    if m is None:
        return "—"
    scale = 100.0 if percent else 1.0
    unit = " %" if percent else ""
    if m["value"] is None:
        return f"unresolved ({m['reason']})"
    text = f"{m['value'] * scale:.{digits}g}"
    if m["uncertainty"] is not None:
        text += f" ± {m['uncertainty'] * scale:.{max(digits - 1, 1)}g}"
    text += unit
    if not m["resolved"]:
        text += f" (unresolved: {m['reason']})"
    return text


def paper_value(quantity: str, system: str, percent: bool = False):
    v = PAPER[quantity].get(system)
    if v is None:
        return "—"
    return f"{v * 100:g} %" if percent else f"{v:g}"
