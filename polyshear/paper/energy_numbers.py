"""The energy part of ``numbers.json`` / ``numbers.md``: φ_c and the dissipation rate per
system beside the paper's statements, and the published version's claim tested.

The paper: φ_c = 0.84–0.86 for its distributions, and "highly polydisperse samples
dissipate energy at a lower rate", due both to the changing jamming conditions and to
the changing nonaffine motion. Tested here as the difference of the dissipation rate per
unit area between the broadest (α = 10) and the narrowest (α = 2) distribution: at the
paper's φ (the claim itself) and at equal φ − φ_c (what is left once the distance to
jamming is the same). A difference more than 2 standard errors below zero confirms a
lower rate.
"""

from __future__ import annotations

import math

from polyshear.paper import energy

PAPER_PHI_C = (0.84, 0.86)
CONFIRM_SIGMAS = 2.0


def _records(results, system: str, which: str) -> list[dict]:
    prefix = f"{system}/{which}/"
    return [r.data for name, r in results.items() if name.startswith(prefix)]


def system_energy(results, system: str) -> dict:
    """φ_c and the dissipation rates of one system from the energy steps' records."""
    if f"{system}/phi_c" not in results:  # a synthetic source: no physics, nothing measured
        none = dict(value=None, uncertainty=None, error="not measured", n_runs=0, reason="synthetic source")
        return dict(phi_c=none, **{w: dict(per_area=none, per_disk=none, drag_share=None, by_radius=None)
                                   for w in ("fixed_phi", "fixed_distance")})
    jam = results[f"{system}/phi_c"].data
    phi_c = dict(value=jam["mean"], uncertainty=jam["error"], error=jam["error_kind"] + f" ({len(jam['seeds'])})",
                 n_disks=jam["n"], per_seed=jam["phi_c"], paper=list(PAPER_PHI_C))
    out = dict(phi_c=phi_c)
    for which in ("fixed_phi", "fixed_distance"):
        recs = _records(results, system, which)
        out[which] = dict(per_area=energy.pooled(recs, "dissipation", "per_area"),
                          per_disk=energy.pooled(recs, "dissipation", "per_disk"),
                          drag_share=_share(recs), by_radius=energy.by_radius(recs) if which == "fixed_phi" else None)
    return out


def _share(records: list[dict]) -> float | None:
    rows = [r["per_disk"] for r in records if "per_disk" in r]
    if not rows:
        return None
    total = sum(r["dissipation"]["value"] for r in rows)
    return sum(r["dissipation_drag"]["value"] for r in rows) / total if total else None


def _difference(a: dict, b: dict) -> tuple[float | None, float | None, str]:
    if a["value"] is None or b["value"] is None:
        return None, None, "not measured"
    err = None if a["uncertainty"] is None or b["uncertainty"] is None else math.hypot(a["uncertainty"], b["uncertainty"])
    kinds = sorted({a["error"].split(" (")[0], b["error"].split(" (")[0]})
    return a["value"] - b["value"], err, ", ".join(kinds)


def claims(systems: dict) -> list[dict]:
    """The energy claims (module docstring), in the rows of `polyshear.paper.numbers.claims`."""
    out = []
    broad, narrow = systems.get("alpha10", {}).get("energy"), systems.get("alpha2", {}).get("energy")
    for which, text in (("fixed_phi", ("broadest (alpha = 10) dissipates less per area than the narrowest "
                                       "(alpha = 2) at the paper's phi: relative difference")),
                        ("fixed_distance", "... and at equal phi - phi_c (what the distance to jamming leaves)")):
        if broad is None or narrow is None:
            out.append(dict(claim=text, paper="lower", ours=None, uncertainty=None, error=None, sigmas=None,
                            verdict="not decided: not measured"))
            continue
        diff, err, kind = _difference(broad[which]["per_area"], narrow[which]["per_area"])
        base = narrow[which]["per_area"]["value"]
        rel = None if diff is None or not base else diff / base
        # ours: the relative difference (α = 10 − α = 2) / α = 2, which reads without units
        row = dict(claim=text, paper="lower", ours=rel, uncertainty=None if err is None or not base else err / base,
                   error=kind, relative=rel, difference=diff, difference_error=err)
        if diff is None or not err:
            out.append(dict(row, sigmas=None, verdict="not decided: " + ("not measured" if diff is None else "no error")))
            continue
        z = diff / err
        verdict = (f"lower: {-z:.1f} standard errors below ({100 * rel:+.1f} %)" if z < -CONFIRM_SIGMAS else
                   f"not lower: {z:+.1f} standard errors ({100 * rel:+.1f} %)")
        out.append(dict(row, sigmas=z, verdict=verdict))
    inside = [(name, e["energy"]["phi_c"]) for name, e in systems.items()
              if e.get("energy") and e["energy"]["phi_c"]["value"] is not None]
    outside = [n for n, p in inside if not (PAPER_PHI_C[0] - CONFIRM_SIGMAS * (p["uncertainty"] or 0) <= p["value"]
                                            <= PAPER_PHI_C[1] + CONFIRM_SIGMAS * (p["uncertainty"] or 0))]
    values = [p["value"] for _, p in inside]
    out.append(dict(claim="phi_c = 0.84-0.86 for the paper's distributions", paper="0.84-0.86",
                    ours=f"{min(values):.4f}-{max(values):.4f}" if values else None, uncertainty=None,
                    error="between-run over seeds", sigmas=None,
                    verdict=("confirmed: every system inside (within 2 standard errors)" if inside and not outside else
                             f"not confirmed: outside for {', '.join(outside)}" if outside else "not decided")))
    return out


def _fmt(m: dict | None, value_error, scale: float = 1.0, digits: int = 3) -> str:
    if m is None or m.get("value") is None:
        return "—"
    err = None if m.get("uncertainty") is None else m["uncertainty"] * scale
    text = value_error(m["value"] * scale, err, digits)
    return text + (" (within-run error only)" if str(m.get("error", "")).startswith("within-run") else "")


def table(systems: dict, settings, value_error) -> str:
    """The Markdown section of the energy numbers; ``value_error(value, error, digits)``
    formats a number (`polyshear.paper.numbers.value_error`, passed in: numbers imports this module)."""
    rows = ["## Jamming point and dissipation rate\n",
            (f"φ_c: {settings.jamming_seeds} packings of N = {settings.jamming_n} per system (`polyshear.jamming`; "
             f"paper: 0.84–0.86). Dissipation rate per unit area (contact + background drag, k/τ, ×10⁻⁶) at the runs' "
             f"φ and at φ = φ_c + {settings.jamming_distance:g}; drag share of the dissipation at the runs' φ "
             f"(mean-field: all of it is the drag against the affine flow).\n"),
            "| system | φ_c | D per area, φ = " + f"{settings.phi:g}" + " | D per area, φ_c + "
            + f"{settings.jamming_distance:g}" + " | drag share |", "|---|---|---|---|---|"]
    from polyshear.paper.presets import SYSTEMS

    for name, e in systems.items():
        en = e.get("energy")
        if not en:
            continue
        share = en["fixed_phi"]["drag_share"]
        rows.append(f"| {SYSTEMS[name].label} | {_fmt(en['phi_c'], value_error, digits=4)} | {_fmt(en['fixed_phi']['per_area'], value_error, 1e6)} "
                    f"| {_fmt(en['fixed_distance']['per_area'], value_error, 1e6)} | "
                    f"{'—' if share is None else f'{100 * share:.2f} %'} |")
    return "\n".join(rows)


__all__ = ["PAPER_PHI_C", "claims", "system_energy", "table"]
