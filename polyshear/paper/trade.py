"""The speed–accuracy trade study (``--figure trade``): one knob at a time, at α = 10.

Around the preset's own setting, each knob takes the values of its ``trade_*`` key while
every other parameter stays put: ``dt`` (integration step), ``n`` (system size),
``strain`` (run length), ``dissipation`` (contact vs mean-field), ``solver_tolerance``
(the contact model's velocity solve) and ``seeds`` (1 … ``trade_seeds`` independent runs
pooled). Two knobs of the analysis re-analyse the preset's own run: ``r_max`` (the
binning's reach, which also ends the far field; the analysis's cost goes with its square)
and ``far_offset`` (where the far field starts, from the same per-block sums, so no new
pass over the frames); the paper calls its results "not sensitive to this choice of
averaging region", and these rows measure that. Within each knob the most accurate value
— smallest dt, largest N, longest run, the contact model, the tightest tolerance, most
seeds, the longest reach — is the reference (for ``far_offset``, the preset's own), and
for every other value we report

- the change of the ⟨Δr²_NA⟩(R) curve: rms over the radius bins both have of
  (curve / reference − 1);
- the change of ⟨A₂,far⟩(R): rms of the difference over the rms of the reference;
- R* ± its jackknife error and its shift from the reference;
- the wall time (simulation + analysis, from the cache records; the analysis alone for
  the analysis knobs, whose simulation is shared) relative to the reference's. Records
  keep the time of the run that computed the entry; with two workers sharing a busy
  machine, timings are indicative (±20 %).

Statistics as a knob: R*'s error against the analysed strain, from the first k of the
longest run's strain blocks (no new pass over the frames) and from pooled seeds, with a
σ ∝ strain^(−1/2) fit that says how much strain (or how many runs of the preset's
length) it takes to state R* to ±0.1.

Paired windows (`polyshear.paired`): two full runs with different dt soon follow
different trajectories, so their difference is mostly run-to-run scatter. The ``paired``
step instead re-runs ``paired_windows`` windows of the preset's α = 10 (and bidisperse)
trajectory from
the same recorded states under each setting — every ``paired_dt`` and
``paired_tolerance`` value, the mean-field model, the preset's own (dt, tolerance) and
the other preconditioners at that same (dt, tolerance), where their truncation errors
differ — against the most accurate (smallest dt, tightest tolerance), with paired jackknife errors over the windows. A setting's bias shows up
there at a level far below the statistical error of a full run (which the table gives
beside it, scaled from the windows to one run's analysed strain).

Outputs: ``trade.png``/``.pdf`` (six panels), ``trade.json`` and ``trade.md``. The
study's scale follows the preset (its N, strain and rate).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from polyshear.paper import cache, steps, style
from polyshear.paper.presets import BROADEST, Settings
from polyshear.paper.scenes import Scene
from polyshear.spec import PRECONDITIONERS

TARGET = 0.1  # the R* precision asked about
PAIRED_SYSTEMS = (BROADEST, "bidisperse")


def knobs(settings: Settings) -> dict[str, list]:
    """knob → [(value, simulation changes)], the reference (most accurate) first."""
    s = settings
    return {
        "dt": [(v, {"dt": v}) for v in sorted(set(s.trade_dt))],
        "n": [(v, {"n": v}) for v in sorted(set(s.trade_n), reverse=True)],
        "strain": [(v, {"strain": v}) for v in sorted(set(s.trade_strain), reverse=True)],
        "dissipation": [(v, {"dissipation": v}) for v in ("contact", "mean-field")],
        "solver_tolerance": [(v, {"solver_tolerance": v, "dissipation": "contact"})
                             for v in sorted(set(s.trade_tolerance))],
    }


def analysis_knobs(settings: Settings) -> dict[str, list]:
    """knob → [(value, results step of the preset's α = 10 run)], the reference first."""
    s = settings
    seed = [s.seed]
    offsets = [s.far_offset] + sorted(set(s.far_offset_values()) - {s.far_offset})
    return {
        "r_max": [(v, _reach_step(s, v)) for v in sorted(set(s.r_max_values()), reverse=True)],
        "far_offset": [(v, steps.results(s, BROADEST, seeds=seed, far_offset=None if v == s.far_offset else v))
                       for v in offsets],
    }


def _reach_step(settings: Settings, r_max: float):
    """The results of the preset's α = 10 run analysed with reach ``r_max`` (labelled so when it is not the preset's)."""
    step = steps.results(dataclasses.replace(settings, r_max=r_max), BROADEST, seeds=[settings.seed])
    if r_max == settings.r_max:
        return step
    tag = f" r_max={r_max:g}"
    inputs = tuple(dataclasses.replace(s, label=s.label + tag) for s in step.inputs)
    return dataclasses.replace(step, inputs=inputs, label=step.label + tag)


ANALYSIS_KINDS = ("accumulate", "results")  # an analysis knob's wall time: its steps past the shared simulation


def paired_variants(settings: Settings) -> list:
    """[name, SimulationSpec changes] of the paired windows, the reference (most accurate) first."""
    s = settings
    dt0, tol0 = min(s.paired_dt), min(s.paired_tolerance)
    ref = {"dt": dt0, "solver_tolerance": tol0, "dissipation": "contact"}
    out = [["reference", ref]]
    out += [[f"dt={v:g}", {**ref, "dt": v}] for v in sorted(set(s.paired_dt)) if v != dt0]
    out += [[f"solver_tolerance={v:g}", {**ref, "solver_tolerance": v}]
            for v in sorted(set(s.paired_tolerance)) if v != tol0]
    preset = {"dt": s.dt, "solver_tolerance": s.solver_tolerance, "dissipation": "contact"}
    at_preset = f"(dt={s.dt:g}, tolerance={s.solver_tolerance:g})"
    out += [["dissipation=mean-field", {"dt": dt0, "dissipation": "mean-field"}], [f"preset {at_preset}", preset]]
    # each preconditioner the preset does not use, at the preset's own (dt, tolerance): at the
    # reference's tight tolerance they all reach the same solution (docs/paper.md, "The trade study")
    out += [[f"preconditioner={p} {at_preset}", {**preset, "preconditioner": p}]
            for p in PRECONDITIONERS if p != s.preconditioner]
    return out


def prefix_blocks(settings: Settings) -> list[int]:
    return sorted({k for k in (2, 3, 4, 6, 8, 12, 16, 20) if k < settings.n_blocks} | {settings.n_blocks})


def needs(settings: Settings) -> dict:
    """Named results steps: ``knob=value``, ``seeds=k``, ``blocks=k`` (of the longest run)."""
    named = {}
    for knob, values in knobs(settings).items():
        for value, changes in values:
            named[f"{knob}={value}"] = steps.results(settings, BROADEST, sim_changes=changes)
    for knob, values in analysis_knobs(settings).items():
        for value, step in values:
            named[f"{knob}={value:g}"] = step
    for k in range(1, settings.trade_seeds + 1):
        named[f"seeds={k}"] = steps.results(settings, BROADEST, seeds=range(k))
    longest = {"strain": max(settings.trade_strain)}
    for k in prefix_blocks(settings):
        named[f"blocks={k}"] = steps.results(settings, BROADEST, sim_changes=longest, blocks=k)
    if settings.source == "simulate":  # a synthetic trajectory has no dynamics to re-run
        for system in PAIRED_SYSTEMS:
            named[f"paired {system}"] = steps.analysis(
                settings, "paired", system, {"variants": paired_variants(settings), "n_windows": settings.paired_windows})
    return named


def wall_seconds(result, kinds=None) -> float:
    """Wall time behind one results entry (from the cache records): every step, or those of ``kinds``."""
    return float(sum(rec["wall_seconds"] for rec in result.records.values() if kinds is None or rec["kind"] in kinds))


def _rms_relative(x, ref):
    ok = np.isfinite(x) & np.isfinite(ref) & (ref != 0)
    return float(np.sqrt(np.mean((x[ok] / ref[ok] - 1.0) ** 2))) if ok.any() else float("nan")


def _rms_difference(x, ref):
    ok = np.isfinite(x) & np.isfinite(ref)
    if not ok.any():
        return float("nan")
    scale = np.sqrt(np.mean(ref[ok] ** 2))
    return float(np.sqrt(np.mean((x[ok] - ref[ok]) ** 2)) / scale) if scale > 0 else float("nan")


def _f(x):
    x = float(x)
    return x if math.isfinite(x) else None


def table(results, settings: Settings) -> dict:
    """The trade table: rows per knob value, the statistics series, and the ±0.1 estimates."""
    rows = []
    groups = {knob: [f"{knob}={v}" for v, _ in values] for knob, values in knobs(settings).items()}
    groups["seeds"] = [f"seeds={k}" for k in range(settings.trade_seeds, 0, -1)]
    analysed = {knob: [f"{knob}={v:g}" for v, _ in values] for knob, values in analysis_knobs(settings).items()}
    for knob, names in {**groups, **analysed}.items():
        kinds = ANALYSIS_KINDS if knob in analysed else None
        ref = results[names[0]]
        ref_wall = wall_seconds(ref, kinds)
        for name in names:
            rows.append(_row(knob, name, results[name], ref, ref_wall, reference=name == names[0], kinds=kinds))
    series = {}
    for label, prefix in (("strain blocks of the longest run", "blocks="), ("pooled seeds", "seeds=")):
        pts = [(float(r.data.attrs["analysed_strain"]), _f(r.data["rstar_error"]), _f(r.data["rstar"]))
               for n, r in results.items() if n.startswith(prefix) and not _unstable(r)]
        pts.sort()
        series[label] = dict(analysed_strain=[p[0] for p in pts], rstar_error=[p[1] for p in pts],
                             rstar=[p[2] for p in pts], **_needed(pts))
    return dict(rows=rows, statistics=series, target=TARGET, paired={system: paired_table(results[f"paired {system}"].data) for system in PAIRED_SYSTEMS
                        if f"paired {system}" in results and not _unstable(results[f"paired {system}"])},
                per_run_strain=float(settings.strain - settings.transient))


def _unstable(result) -> str:
    return str(result.data.attrs.get("unstable", ""))


def _row(knob: str, name: str, result, ref, ref_wall: float, reference: bool, kinds=None) -> dict:
    """One trade-table row: the change of ``result`` from ``ref`` (see the module doc); its
    wall time counts the steps of ``kinds`` (all for None)."""
    wall = wall_seconds(result, kinds)
    row = dict(knob=knob, value=name.split("=", 1)[1], reference=reference, wall_seconds=wall,
               wall_relative=wall / ref_wall if ref_wall > 0 else None, unstable=_unstable(result) or None,
               wall_covers="analysis" if kinds else "simulation and analysis")
    keys = ("msd_change", "a2_far_change", "msd_noise", "a2_far_noise", "rstar", "rstar_error", "rstar_shift",
            "beta", "beta_error")
    if row["unstable"] or _unstable(ref):
        return dict(row, **dict.fromkeys(keys), rstar_reason="unstable", analysed_strain=None)
    res = result.data
    return dict(
        row,
        msd_change=_f(_rms_relative(res["msd"].values, ref.data["msd"].values)),
        a2_far_change=_f(_rms_difference(res["a2_far"].values, ref.data["a2_far"].values)),
        # the same measures of this row's own statistical error: a change below them is noise
        msd_noise=_f(_rms_relative(res["msd"].values + res["msd_error"].values, res["msd"].values)),
        a2_far_noise=_f(_rms_difference(res["a2_far"].values + res["a2_far_error"].values, res["a2_far"].values)),
        rstar=_f(res["rstar"]), rstar_error=_f(res["rstar_error"]),
        rstar_shift=_f(float(res["rstar"]) - float(ref.data["rstar"])),
        rstar_reason=str(res["rstar"].attrs.get("reason", "")),
        beta=_f(res["beta"]), beta_error=_f(res["beta_error"]),
        analysed_strain=float(res.attrs["analysed_strain"]))


def _rms(a) -> float | None:
    a = np.asarray(a, dtype=float)
    return _f(np.sqrt(np.nanmean(a**2))) if np.isfinite(a).any() else None


def paired_table(ds) -> dict:
    """Rows of the paired windows: rms over the radius bins of each change and of its
    paired error; cost per unit strain relative to the reference; and the reference's
    statistical error of ⟨A₂,far⟩ scaled to one full run of the trajectory."""
    names = [str(v) for v in ds["variant"].values]
    window = float(ds.attrs["window"])
    per_strain = ds["seconds_per_window"].values / window
    rows = []
    for k, name in enumerate(names):
        v = ds.isel(variant=k)
        rows.append(dict(variant=name, changes=str(v["changes"].values),
                         unstable=str(v["unstable"].values) or None if "unstable" in v else None, cost_relative=_f(per_strain[k] / per_strain[0]),
                         solver_iterations=_f(v["solver_iterations"]),
                         msd_change=_rms(v["msd_change"]), msd_change_error=_rms(v["msd_change_error"]),
                         a2_far_change=_rms(v["a2_far_change"]), a2_far_change_error=_rms(v["a2_far_change_error"])))
    run_windows = (float(ds.attrs["strain"]) - float(ds.attrs["transient"])) / window
    ref = ds.isel(variant=0)
    from polyshear.solve.two_level import MIN_GRID, grid_side

    # in a box under MIN_GRID blocks per side two-level runs as Jacobi (its rows then agree)
    falls_back = grid_side(float(ds.attrs["box_length"])) < MIN_GRID
    return dict(rows=rows, n_windows=int(ds.attrs["n_windows"]), window=window, two_level_is_jacobi=falls_back,
                run_msd_error=_rms(ref["msd_error"] / ref["msd"] * np.sqrt(ds.attrs["n_windows"] / run_windows)),
                run_a2_far_error=_rms(ref["a2_far_error"] * np.sqrt(ds.attrs["n_windows"] / run_windows)))


def _needed(pts) -> dict:
    """Fit σ = c / sqrt(strain) to the finite errors; the strain that gives σ = TARGET."""
    good = [(g, e) for g, e, _ in pts if e is not None and e > 0]
    if len(good) < 2:
        return dict(fit_c=None, strain_for_target=None, note="fewer than two finite errors: no estimate")
    g, e = np.array(good).T
    c = float(np.exp(np.mean(np.log(e) + 0.5 * np.log(g))))
    return dict(fit_c=c, strain_for_target=(c / TARGET) ** 2, note="")


def draw(results, settings, layout, provenance) -> list:
    """The trade-study figure (not in the paper) plus ``trade.json`` and ``trade.md``.

    (a) change of ⟨Δr²_NA⟩(R) and (b) of ⟨A₂,far⟩(R) versus relative wall time, one
    line per knob through its values (reference: 1 on the x axis, 0 on the y axis);
    (c) R* ± error versus relative wall time; (d) R*'s error versus analysed strain
    (strain blocks of the longest run, pooled seeds) with the σ ∝ strain^(−1/2) fit and
    the ±0.1 target; (e), (f) the paired-window changes of ⟨Δr²_NA⟩(R) and ⟨A₂,far⟩(R)
    ± their paired errors against the cost per unit strain, with the statistical error
    of one full run for scale."""
    tab = table(results, settings)
    with style.paper_style():
        fig, axes = style.figure(style.WIDE, 7.5, nrows=3, ncols=2)
        markers = dict(dt="o", n="s", strain="^", dissipation="D", solver_tolerance="v", seeds="P", r_max="X",
                       far_offset="*")
        for knob in markers:
            rows = [r for r in tab["rows"] if r["knob"] == knob]
            wall = [r["wall_relative"] or np.nan for r in rows]
            for ax, key in ((axes[0, 0], "msd_change"), (axes[0, 1], "a2_far_change")):
                y = [np.nan if r[key] is None else r[key] for r in rows]
                ax.plot(wall, y, marker=markers[knob], label=knob)
                for w, v, r in zip(wall, y, rows):
                    ax.annotate(r["value"], (w, v), fontsize=5, xytext=(2, 2), textcoords="offset points")
            y = [np.nan if r["rstar"] is None else r["rstar"] for r in rows]
            e = [0.0 if r["rstar_error"] is None else r["rstar_error"] for r in rows]
            axes[1, 0].errorbar(wall, y, yerr=e, marker=markers[knob], linestyle="none", label=knob)
        axes[0, 0].set_ylabel("rms relative change of ⟨Δr²_NA⟩(R)")
        axes[0, 1].set_ylabel("rms change of ⟨A₂,far⟩(R) / rms")
        axes[1, 0].set_ylabel("R* / ⟨R⟩")
        for ax in (axes[0, 0], axes[0, 1], axes[1, 0]):
            ax.set_xscale("log")
            ax.set_xlabel("wall time / reference's")
        axes[0, 0].legend(ncol=2)
        ax = axes[1, 1]
        for (label, ser), m in zip(tab["statistics"].items(), ("o", "P")):
            g = np.array(ser["analysed_strain"], dtype=float)
            e = np.array([np.nan if v is None else v for v in ser["rstar_error"]], dtype=float)
            ax.plot(g, e, marker=m, linestyle="none", label=label)
            if ser["fit_c"]:
                grid = np.geomspace(g.min(), max(g.max(), ser["strain_for_target"]), 50)
                ax.plot(grid, ser["fit_c"] / np.sqrt(grid), linewidth=0.7,
                        label=f"σ ∝ γ^-1/2: ±{TARGET} at γ ≈ {ser['strain_for_target']:.3g}")
        ax.axhline(TARGET, color="0.5", linestyle=":", linewidth=0.7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("analysed strain (summed over pooled runs)")
        ax.set_ylabel("jackknife error of R*")
        ax.legend()
        for (system, paired), (marker, color) in zip(tab["paired"].items(), (("o", "C0"), ("s", "C1"))):
            for ax, key, scale in ((axes[2, 0], "msd_change", "run_msd_error"),
                                   (axes[2, 1], "a2_far_change", "run_a2_far_error")):
                for r in paired["rows"][1:]:
                    y = np.nan if r[key] is None else max(r[key], 1e-12)
                    e = 0.0 if r[key + "_error"] is None else r[key + "_error"]
                    ax.errorbar([r["cost_relative"] or np.nan], [y], yerr=[[min(e, 0.9 * y)], [e]], marker=marker,
                                linestyle="none", color=color)
                    ax.annotate(r["variant"], (r["cost_relative"] or np.nan, y), fontsize=5, xytext=(2, 2),
                                textcoords="offset points")
                if paired[scale] is not None:
                    ax.axhline(paired[scale], color=color, linestyle=":", linewidth=0.7,
                               label=f"{system}: statistical error of one run")
        for ax, label in ((axes[2, 0], "rms relative change of ⟨Δr²_NA⟩(R)"), (axes[2, 1], "rms change of ⟨A₂,far⟩(R)")):
            ax.set_ylabel(label)
            if tab["paired"]:
                ax.legend()
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("cost per unit strain / reference's (paired windows)")
        fig.suptitle(f"speed–accuracy trade at α = 10 (preset {settings.preset})")
        fig.tight_layout()
        png, pdf = layout.figure("trade", "png"), layout.figure("trade", "pdf")
        style.save(fig, png, pdf, provenance)
    cache.write_json(layout.trade_json, dict(provenance, **tab))
    cache.write_text(layout.trade_md, markdown(tab, settings))
    return [png, pdf, layout.trade_json, layout.trade_md]


def markdown(tab: dict, settings: Settings) -> str:
    def num(x, spec=".3g"):
        return "—" if x is None else format(x, spec)

    lines = [f"# Speed–accuracy trade at α = 10, preset `{settings.preset}`", "",
             "Δ columns: change from the knob's reference (see `polyshear/paper/trade.py`); in brackets the "
             "same measure of the row's own statistical error, below which a change is noise.", "",
             "| knob | value | wall (s) | wall / ref | Δ⟨Δr²_NA⟩(R) | Δ⟨A₂,far⟩(R) | R* | ΔR* | β |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in tab["rows"]:
        if r.get("unstable"):
            lines.append(f"| {r['knob']} | {r['value']}{' (ref)' if r['reference'] else ''} | {r['wall_seconds']:.1f} "
                         f"| {num(r['wall_relative'])} | unstable: {r['unstable']} | | | | |")
            continue
        rstar = (f"{num(r['rstar'])} ± {num(r['rstar_error'], '.2g')}" if r["rstar"] is not None
                 else f"none ({r['rstar_reason']})")
        beta = f"{num(r['beta'])} ± {num(r['beta_error'], '.2g')}"
        lines.append(f"| {r['knob']} | {r['value']}{' (ref)' if r['reference'] else ''} | {r['wall_seconds']:.1f} "
                     f"| {num(r['wall_relative'])} | {num(r['msd_change'], '.2g')} ({num(r['msd_noise'], '.2g')}) "
                     f"| {num(r['a2_far_change'], '.2g')} ({num(r['a2_far_noise'], '.2g')}) | {rstar} "
                     f"| {num(r['rstar_shift'])} | {beta} |")
    lines += ["", f"The r_max and far_offset rows re-analyse one run (seed {settings.seed}): their wall time is the "
              "analysis alone, and far_offset's needs no new pass over the frames (the far field is averaged from "
              "the same per-block sums)."]
    lines += ["", f"R* to ±{TARGET} (fit σ = c γ^(−1/2) over the analysed strain γ; one run of this preset "
              f"analyses γ = {tab['per_run_strain']:g}):", ""]
    for label, ser in tab["statistics"].items():
        if ser["strain_for_target"] is None:
            lines.append(f"- {label}: {ser['note']}")
        else:
            runs = ser["strain_for_target"] / tab["per_run_strain"]
            lines.append(f"- {label}: c = {ser['fit_c']:.3g}, γ ≈ {ser['strain_for_target']:.3g} "
                         f"(≈ {math.ceil(runs)} runs of this preset's length)")
    if not tab["paired"]:
        lines += ["", "Paired windows: not run (they need simulated trajectories)."]
    for system, paired in tab["paired"].items():
        lines += ["", f"Paired windows, {system}: {paired['n_windows']} windows of Δγ = {paired['window']:g} re-run "
                  "from the same recorded states under each setting, against the reference; in brackets the paired "
                  f"error. For scale, the statistical error of one full run: {num(paired['run_msd_error'], '.2g')} "
                  f"(relative) for ⟨Δr²_NA⟩(R), {num(paired['run_a2_far_error'], '.2g')} for ⟨A₂,far⟩(R).", "",
                  "| setting | cost / ref | CG it/step | Δ⟨Δr²_NA⟩(R) rel | Δ⟨A₂,far⟩(R) |", "|---|---|---|---|---|"]
        for r in paired["rows"]:
            if r.get("unstable"):
                lines.append(f"| {r['variant']} | unstable: {r['unstable']} | | | |")
                continue
            lines.append(f"| {r['variant']} | {num(r['cost_relative'])} | {num(r['solver_iterations'])} "
                         f"| {num(r['msd_change'], '.2g')} ({num(r['msd_change_error'], '.2g')}) "
                         f"| {num(r['a2_far_change'], '.2g')} ({num(r['a2_far_change_error'], '.2g')}) |")
        if paired.get("two_level_is_jacobi") and any(r["variant"].startswith("preconditioner=two-level")
                                                     for r in paired["rows"]):
            from polyshear.solve.two_level import BLOCK_SIDE, MIN_GRID

            lines += ["", f"(two-level ran as Jacobi here: its coarse grid needs at least {MIN_GRID} blocks of "
                      f"{BLOCK_SIDE:g} ⟨R⟩ per box side, `polyshear.solve.two_level`)"]
    return "\n".join(lines) + "\n"


SCENE = Scene("trade", "speed-accuracy trade study at alpha = 10 (figure + trade.json/.md)", draw, needs, kind="table",
              reports_unstable=True)
