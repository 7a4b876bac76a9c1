"""``numbers.json`` and ``numbers.md``: the paper's quoted numbers beside ours.

Per system: δ (analytic, and sampled from the run's radii with a bootstrap error), and
where the analyses give them β (power-law exponent of ⟨Δr²_NA⟩ vs R; the paper quotes
it at α = 10), R* (zero of the quadratic fit of ⟨A₂,far⟩ vs R) and the fraction of disks
above R* (sampled from the run, and from the distribution). Every measured number is
``{"value", "uncertainty", "error", "resolved", "reason"}``: ``error`` says which
uncertainty it is — the between-run error of a pool of 3 or more seeds wherever the
results hold one, else "within-run error only" (the block jackknife of the strain
blocks, which does not cover the scatter between seeds). ``resolved`` is False, with the
reason, when the statistics cannot state it — no zero crossing inside the data, an
undefined error, or a value within two standard errors of zero (β) or an R* whose error
exceeds a quarter of the fitted radius range — and the value is still reported.

``claims``: each claim of the paper (β = −0.18 and R* ≈ 1.7 at α = 10, the fraction above
R* at the narrowest and broadest distributions, R* growing with δ) with our value, its
error (which kind), the distance in standard errors and a verdict: confirmed when the
paper's value is within 2 standard errors (R* growing: a slope of R* against δ more than
2 standard errors above zero).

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


WITHIN_ONLY = "within-run error only"
CONFIRM_SIGMAS = 2.0


def measured(value, uncertainty, reason: str | None = None, error: str = WITHIN_ONLY) -> dict:
    """A measured number; NaN/None become None and unresolved (with ``reason``)."""
    value = _finite(value)
    uncertainty = _finite(uncertainty)
    if value is None:
        return dict(value=None, uncertainty=uncertainty, error=error, resolved=False, reason=reason or "not measurable")
    if uncertainty is None:
        return dict(value=value, uncertainty=None, error=error, resolved=False, reason=reason or "no statistical error")
    return dict(value=value, uncertainty=uncertainty, error=error, resolved=reason is None, reason=reason)


def chosen_error(res, name: str, within) -> tuple[float | None, str]:
    """(error of ``name``, which kind): between runs where the pool has one, else ``within``."""
    between = f"{name}_error_between_runs"
    if between in res and _finite(res[between].values) is not None:
        return float(res[between]), f"between-run ({int(res['n_runs'])} runs)"
    kind = WITHIN_ONLY
    if "n_runs" in res:
        kind += f" ({int(res['n_runs'])} run{'s' if int(res['n_runs']) != 1 else ''}: no between-run error)"
    return _finite(within), kind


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
    if m.get("error", WITHIN_ONLY).startswith(WITHIN_ONLY):
        text += " (within-run error only)"
    return text


def paper_value(quantity: str, system: str, percent: bool = False):
    v = PAPER[quantity].get(system)
    if v is None:
        return "—"
    return f"{v * 100:g} %" if percent else f"{v:g}"


def _fraction_distribution_error(res) -> float | None:
    """Half the change of P(R > R*) over R* ± its within-run error (the distribution's fraction)."""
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

    beta = float(res["beta"])
    beta_err, beta_kind = chosen_error(res, "beta", res["beta_error"].values)
    beta_reason = None
    if math.isfinite(beta) and beta_err is not None and abs(beta) < 2 * beta_err:
        beta_reason = "within two standard errors of zero"
    rstar = float(res["rstar"])
    rstar_err, rstar_kind = chosen_error(res, "rstar", res["rstar_error"].values)
    reason = str(res["rstar"].attrs.get("reason", "")) or None
    if reason is None and rstar_err is None:
        reason = str(res["rstar_error"].attrs.get("note", "")) or None
    r = res["radius_mean"].values
    span = float(np.nanmax(r) - np.nanmin(r)) if np.isfinite(r).any() else float("nan")
    if reason is None and math.isfinite(rstar) and rstar_err is not None and rstar_err > 0.25 * span:
        reason = f"error {rstar_err:.2g} exceeds a quarter of the fitted radius range {span:.3g}"
    frac_reason = None if reason is None else "R* unresolved"
    coef = res["rstar_fit_coefficients"].values
    slope = float(np.polyval(np.polyder(coef), rstar)) if math.isfinite(rstar) and np.all(np.isfinite(coef)) else None
    dist, alpha = res.attrs["trajectory_distribution"], float(res.attrs["trajectory_alpha"])
    frac_s_err, frac_s_kind = chosen_error(res, "fraction_above_rstar_sampled",
                                           res.attrs.get("fraction_above_rstar_sampled_error"))
    frac_d_err, frac_d_kind = chosen_error(res, "fraction_above_rstar_distribution", _fraction_distribution_error(res))
    return dict(
        delta=dict(distribution=sizes.moments(dist, alpha)["delta"],
                   sampled=measured(float(res["delta_sampled"]), res.attrs.get("delta_sampled_error"),
                                    error="bootstrap over disks")),
        beta=measured(beta, beta_err, beta_reason, beta_kind),
        r_star=measured(rstar, rstar_err, reason, rstar_kind),
        # the paper's picture: <A2,far> falls through zero (small disks weak, large strong)
        r_star_crossing=None if slope is None else ("falling, as in the paper" if slope < 0 else
                                                   "rising: the opposite of the paper's sign structure"),
        fraction_above_r_star=dict(
            sampled=measured(float(res["fraction_above_rstar_sampled"]), frac_s_err, frac_reason, frac_s_kind),
            distribution=measured(float(res["fraction_above_rstar_distribution"]), frac_d_err, frac_reason,
                                  frac_d_kind)),
        n_runs=int(res["n_runs"]) if "n_runs" in res else 1,
        n_disks=int(res.attrs["trajectory_n"]), n_windows=int(res.attrs["n_windows"]),
        analysed_strain=float(res.attrs["analysed_strain"]),
    )


def _against(claim: str, paper: float, m: dict | None) -> dict:
    """A claim with one paper value against one measured number."""
    out = dict(claim=claim, paper=paper, ours=None if m is None else m["value"],
               uncertainty=None if m is None else m["uncertainty"], error=None if m is None else m["error"])
    if m is None or m["value"] is None or not m["uncertainty"]:
        return dict(out, sigmas=None, verdict="not decided: " + ("not measured" if m is None or m["value"] is None
                                                                 else "no error"))
    z = (m["value"] - paper) / m["uncertainty"]
    verdict = (f"confirmed: within {abs(z):.1f} standard errors" if abs(z) <= CONFIRM_SIGMAS else
               f"not confirmed: {abs(z):.1f} standard errors away")
    return dict(out, sigmas=z, verdict=verdict)


def _growth(systems: dict) -> dict:
    """R* against δ: the weighted least-squares slope over the systems with an R* and an error."""
    pts = [(e["delta"]["distribution"], e["r_star"]["value"], e["r_star"]["uncertainty"], e["r_star"]["error"])
           for e in systems.values() if e["r_star"]["value"] is not None and e["r_star"]["uncertainty"]]
    claim = "R* grows for broader size distributions (inset of Fig. 4b)"
    if len(pts) < 2:
        return dict(claim=claim, paper="grows", ours=None, uncertainty=None, error=None, sigmas=None,
                    verdict=f"not decided: {len(pts)} system(s) with an R* and an error")
    d, r, e = (np.array([p[i] for p in pts], dtype=float) for i in range(3))
    w = 1.0 / e**2
    dm = np.sum(w * d) / np.sum(w)
    slope = float(np.sum(w * (d - dm) * r) / np.sum(w * (d - dm) ** 2))
    err = float(1.0 / np.sqrt(np.sum(w * (d - dm) ** 2)))
    kinds = sorted({p[3].split(" (")[0] for p in pts})
    z = slope / err
    verdict = (f"confirmed: slope {z:.1f} standard errors above zero" if z > CONFIRM_SIGMAS else
               f"not confirmed: slope {z:.1f} standard errors from zero")
    return dict(claim=claim, paper="grows", ours=slope, uncertainty=err, error=", ".join(kinds), sigmas=z,
                verdict=verdict, systems=len(pts))


def claims(systems: dict) -> list[dict]:
    """Every claim of the paper against the ensemble (module docstring)."""
    def get(name, *keys):
        e = systems.get(name)
        for k in keys:
            e = None if e is None else e[k]
        return e

    return [
        _against("beta = -0.18 at alpha = 10", PAPER["beta"]["alpha10"], get("alpha10", "beta")),
        _against("R* = 1.7 at alpha = 10", PAPER["r_star"]["alpha10"], get("alpha10", "r_star")),
        _against("39 % of disks above R* for the narrowest distribution (alpha = 2)",
                 PAPER["fraction_above"]["alpha2"], get("alpha2", "fraction_above_r_star", "sampled")),
        _against("39 % of disks above R* for the narrowest distribution, read as alpha = 3",
                 PAPER["fraction_above"]["alpha2"], get("alpha3", "fraction_above_r_star", "sampled")),
        _against("9 % of disks above R* for the broadest distribution (alpha = 10)",
                 PAPER["fraction_above"]["alpha10"], get("alpha10", "fraction_above_r_star", "sampled")),
        _growth(systems),
    ]


def _claim_row(c: dict) -> str:
    ours = "—" if c["ours"] is None else c["ours"] if isinstance(c["ours"], str) else value_error(c["ours"], c["uncertainty"])
    kind = c["error"] or "—"
    if kind.startswith(WITHIN_ONLY):
        kind = WITHIN_ONLY
    sig = "—" if c["sigmas"] is None else f"{c['sigmas']:+.1f}"
    return f"| {c['claim']} | {c['paper']} | {ours} | {kind} | {sig} | {c['verdict']} |"


def needs(settings):
    from polyshear.paper import energy, steps
    from polyshear.paper.figures.common import ALL_SYSTEMS, need_results

    return {**{n.name: steps.request(n, settings) for n in need_results(*ALL_SYSTEMS)},
            **energy.needs(settings, ALL_SYSTEMS)}



def runs_size(s) -> str:
    """How the systems' sizes were chosen: fixed N, or one box side L with N per system."""
    if getattr(s, "box_length", 0) > 0:
        from polyshear.paper import presets

        ns = ", ".join(f"{presets.SYSTEMS[k].label} {s.spec(k).n}" for k in presets.SYSTEMS)
        return f"L = {s.box_length:g} ⟨R⟩ for every system (N: {ns})"
    return f"N = {s.n} (bidisperse {s.n_bidisperse})"

def draw(results, settings, layout, provenance) -> list:
    """Write numbers.json and numbers.md (the paper's quoted numbers beside ours)."""
    from polyshear.paper import cache, energy_numbers
    from polyshear.paper.presets import SYSTEMS

    systems = {}
    for name, result in results.items():
        if name not in SYSTEMS:
            continue  # the energy steps (energy_numbers)
        entry = system_numbers(result.data)
        entry["paper"] = {q: PAPER[q].get(name) for q in PAPER}
        sim = [s for s in _closure(result.step) if s.kind in ("simulate", "synthetic")][0]
        entry["run"] = dict(sim.params, source=sim.kind, step=result.step.key)
        systems[name] = entry
    for name, entry in systems.items():
        entry["energy"] = energy_numbers.system_energy(results, name)
    verdicts = claims(systems) + energy_numbers.claims(systems)
    doc = dict(provenance, systems=systems, claims=verdicts,
               paper_notes=__doc__.split("The paper's values: ")[1].split("``claims``")[0].strip())
    cache.write_json(layout.numbers_json, doc)
    rows = ["| system | N | runs | δ (distribution) | δ (sampled) | δ paper | β | β paper | R* | crossing | R* paper "
            "| above R* (sampled) | above R* (distribution) | paper |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, e in systems.items():
        f = e["fraction_above_r_star"]
        rows.append(" | ".join([
            f"| {SYSTEMS[name].label}", str(e["n_disks"]), str(e["n_runs"]), f"{e['delta']['distribution']:.3f}",
            fmt(e["delta"]["sampled"]), paper_value("delta", name), fmt(e["beta"], 2), paper_value("beta", name),
            fmt(e["r_star"]), (e["r_star_crossing"] or "—").split(",")[0].split(":")[0], paper_value("r_star", name), fmt(f["sampled"], 2, percent=True),
            fmt(f["distribution"], 2, percent=True), paper_value("fraction_above", name, percent=True)]) + " |")
    s = settings
    header = (f"# Quoted numbers, preset `{s.preset}`\n\n"
              f"Runs: {runs_size(s)}, φ = {s.phi}, γ̇ = {s.strain_rate:g}, strain "
              f"{s.transient:g}–{s.strain:g}, dt = {s.dt:g}, {s.dissipation} dissipation, {s.contact_law} law, "
              f"seeds {s.seed}… ({s.seeds} per system, {s.seeds_broadest or s.seeds} at α = 10), source {s.source}; "
              f"windows Δγ = {s.window:g}, far field R_i + {s.far_offset:g} ≤ r ≤ {s.r_max:g}. Errors: between runs "
              f"(leave-one-run-out jackknife) where 3 or more seeds are pooled; otherwise the block jackknife over "
              f"{s.n_blocks} strain blocks, marked \"within-run error only\" (δ: bootstrap over disks).\n\n")
    claim_rows = ["| claim of the paper | paper | ours | error | (ours − paper)/σ | verdict |", "|---|---|---|---|---|---|",
                  *map(_claim_row, verdicts)]
    cache.write_text(layout.numbers_md, header + "\n".join(rows) + "\n\n" + energy_numbers.table(systems, settings, value_error)
                     + "\n\n## The paper's claims\n\n" + "\n".join(claim_rows) + "\n")
    return [layout.numbers_json, layout.numbers_md]


def _closure(step):
    from polyshear.paper.pipeline import closure

    return closure([step])


SCENE = Scene("numbers", "numbers.json + numbers.md: delta, beta, R*, fraction above R* beside the paper",
              draw, needs, kind="table")
