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

import numpy as np

from polyshear.paper.scenes import Scene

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


def value_error(value: float, error: float | None, digits: int = 3) -> str:
    """``value ± error`` with the error to two significant digits and the value to match."""
    if error is None or not math.isfinite(error) or error <= 0:
        return f"{value:.{digits}g}"
    decimals = max(0, 1 - math.floor(math.log10(error)))
    return f"{value:.{decimals}f} ± {error:.{decimals}f}"


def fmt(m: dict | None, digits: int = 3, percent: bool = False) -> str:
    """``value ± error`` (or ``unresolved``) for the Markdown table."""
    if m is None:
        return "—"
    scale = 100.0 if percent else 1.0
    unit = " %" if percent else ""
    if m["value"] is None:
        return f"unresolved ({m['reason']})"
    err = None if m["uncertainty"] is None else m["uncertainty"] * scale
    text = value_error(m["value"] * scale, err, digits) + unit
    if not m["resolved"]:
        text += f" (unresolved: {m['reason']})"
    return text


def paper_value(quantity: str, system: str, percent: bool = False):
    v = PAPER[quantity].get(system)
    if v is None:
        return "—"
    return f"{v * 100:g} %" if percent else f"{v:g}"


def _fraction_distribution_error(res) -> float | None:
    """Half the change of P(R > R*) over R* ± its error (the distribution's fraction)."""
    from polyshear import sizes

    rstar, err = float(res["rstar"]), float(res["rstar_error"])
    if not (math.isfinite(rstar) and math.isfinite(err)):
        return None
    dist, alpha = res.attrs["trajectory_distribution"], float(res.attrs["trajectory_alpha"])
    lo, hi = (1.0 - float(sizes.cdf(rstar + s * err, dist, alpha)) for s in (-1, 1))
    return 0.5 * abs(lo - hi)


def system_numbers(res) -> dict:
    """The quoted numbers of one system from its results Dataset."""
    from polyshear import sizes

    beta, beta_err = float(res["beta"]), float(res["beta_error"])
    beta_reason = None
    if math.isfinite(beta) and math.isfinite(beta_err) and abs(beta) < 2 * beta_err:
        beta_reason = "within two standard errors of zero"
    rstar, rstar_err = float(res["rstar"]), float(res["rstar_error"])
    reason = str(res["rstar"].attrs.get("reason", "")) or None
    if reason is None and not math.isfinite(rstar_err):
        reason = str(res["rstar_error"].attrs.get("note", "")) or None
    r = res["radius_mean"].values
    span = float(np.nanmax(r) - np.nanmin(r)) if np.isfinite(r).any() else float("nan")
    if reason is None and math.isfinite(rstar) and math.isfinite(rstar_err) and rstar_err > 0.25 * span:
        reason = f"error {rstar_err:.2g} exceeds a quarter of the fitted radius range {span:.3g}"
    frac_reason = None if reason is None else "R* unresolved"
    coef = res["rstar_fit_coefficients"].values
    slope = float(np.polyval(np.polyder(coef), rstar)) if math.isfinite(rstar) and np.all(np.isfinite(coef)) else None
    dist, alpha = res.attrs["trajectory_distribution"], float(res.attrs["trajectory_alpha"])
    return dict(
        delta=dict(distribution=sizes.moments(dist, alpha)["delta"],
                   sampled=measured(float(res["delta_sampled"]), res.attrs.get("delta_sampled_error"))),
        beta=measured(beta, beta_err, beta_reason),
        r_star=measured(rstar, rstar_err, reason),
        # the paper's picture: <A2,far> falls through zero (small disks weak, large strong)
        r_star_crossing=None if slope is None else ("falling, as in the paper" if slope < 0 else
                                                   "rising: the opposite of the paper's sign structure"),
        fraction_above_r_star=dict(
            sampled=measured(float(res["fraction_above_rstar_sampled"]),
                             res.attrs.get("fraction_above_rstar_sampled_error"), frac_reason),
            distribution=measured(float(res["fraction_above_rstar_distribution"]),
                                  _fraction_distribution_error(res), frac_reason)),
        n_disks=int(res.attrs["trajectory_n"]), n_windows=int(res.attrs["n_windows"]),
        analysed_strain=float(res.attrs["analysed_strain"]),
    )


def needs(settings):
    from polyshear.paper.figures.common import ALL_SYSTEMS, need_results

    return need_results(*ALL_SYSTEMS)


def draw(results, settings, layout, provenance) -> list:
    """Write numbers.json and numbers.md (the paper's quoted numbers beside ours)."""
    from polyshear.paper import cache
    from polyshear.paper.presets import SYSTEMS

    systems = {}
    for name, result in results.items():
        entry = system_numbers(result.data)
        entry["paper"] = {q: PAPER[q].get(name) for q in PAPER}
        sim = [s for s in _closure(result.step) if s.kind in ("simulate", "synthetic")][0]
        entry["run"] = dict(sim.params, source=sim.kind, step=result.step.key)
        systems[name] = entry
    doc = dict(provenance, systems=systems, paper_notes=__doc__.split("The paper's values: ")[1].strip())
    cache.write_json(layout.numbers_json, doc)
    rows = ["| system | N | δ (distribution) | δ (sampled) | δ paper | β | β paper | R* | crossing | R* paper "
            "| above R* (sampled) | above R* (distribution) | paper |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, e in systems.items():
        f = e["fraction_above_r_star"]
        rows.append(" | ".join([
            f"| {SYSTEMS[name].label}", str(e["n_disks"]), f"{e['delta']['distribution']:.3f}",
            fmt(e["delta"]["sampled"]), paper_value("delta", name), fmt(e["beta"], 2), paper_value("beta", name),
            fmt(e["r_star"]), (e["r_star_crossing"] or "—").split(",")[0].split(":")[0], paper_value("r_star", name), fmt(f["sampled"], 2, percent=True),
            fmt(f["distribution"], 2, percent=True), paper_value("fraction_above", name, percent=True)]) + " |")
    s = settings
    header = (f"# Quoted numbers, preset `{s.preset}`\n\n"
              f"Runs: N = {s.n} (bidisperse {s.n_bidisperse}), φ = {s.phi}, γ̇ = {s.strain_rate:g}, strain "
              f"{s.transient:g}–{s.strain:g}, dt = {s.dt:g}, {s.dissipation} dissipation, {s.contact_law} law, "
              f"seed {s.seed}, source {s.source}; windows Δγ = {s.window:g}, far field R_i + {s.far_offset:g} ≤ r "
              f"≤ {s.r_max:g}, errors: block jackknife over {s.n_blocks} strain blocks (δ: bootstrap over disks).\n\n")
    cache.write_text(layout.numbers_md, header + "\n".join(rows) + "\n")
    return [layout.numbers_json, layout.numbers_md]


def _closure(step):
    from polyshear.paper.pipeline import closure

    return closure([step])


SCENE = Scene("numbers", "numbers.json + numbers.md: delta, beta, R*, fraction above R* beside the paper",
              draw, needs, kind="table")
