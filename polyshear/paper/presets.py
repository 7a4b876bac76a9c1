"""Presets (``quick``, ``paper``, ``ensemble``) and ``--set key=value`` overrides: one validated `Settings`.

`Settings` is flat: simulation keys (the `SimulationSpec` fields shared by every system,
plus ``n_bidisperse``), analysis keys and trade-study keys. ``resolve(preset, ["n=1000"])``
parses each value with the type of its default, refuses unknown keys and bad values with
`InputError`, and validates the result by building every `SimulationSpec` it implies.

Setting ``n`` without ``n_bidisperse`` scales the bidisperse system with it
(N_bi = round(N × 3098 / 2500), the paper's ratio, which keeps the two boxes the same size).
``box_length=100`` instead gives every system the same box side, as the paper does
("we keep L/⟨R⟩ = 100 constant"), and N follows from φ and each distribution's ⟨R²⟩.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from polyshear import sizes
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec

BIDISPERSE_PER_EXPONENTIAL = 3098 / 2500


@dataclass(frozen=True)
class System:
    """One size distribution of the paper."""

    name: str
    distribution: str
    alpha: float

    @property
    def label(self) -> str:
        return "bidisperse" if self.distribution == "bidisperse" else f"α = {self.alpha:g}"


SYSTEMS = {
    s.name: s
    for s in [
        *(System(f"alpha{a}", "exponential", float(a)) for a in (2, 3, 4, 5, 10)),
        System("bidisperse", "bidisperse", 10.0),
    ]
}
BROADEST = "alpha10"
SOURCES = ("simulate", "synthetic")
FLOW_FRAMES = ("absolute", "relative")

# keys of SimulationSpec that a preset sets for every system (distribution and alpha
# belong to the system)
_SPEC_KEYS = tuple(f.name for f in dataclasses.fields(SimulationSpec) if f.name not in ("distribution", "alpha"))

# one source of truth for the simulation defaults
_SPEC_DEFAULTS = SimulationSpec()


@dataclass(frozen=True)
class Settings:
    preset: str
    # where trajectories come from: "simulate" (the model) or "synthetic" (random disks
    # with a prescribed A2 pattern and noise: no physics, for checking figures in seconds)
    source: str = "simulate"
    # simulation (defaults: SimulationSpec's, which are the paper's)
    n: int = _SPEC_DEFAULTS.n
    n_bidisperse: int = 3098
    # > 0: every system gets this box side (in ⟨R⟩) and N follows from φ and its ⟨R²⟩, the
    # paper's "we keep L/⟨R⟩ = 100 constant"; 0: N fixed (n, n_bidisperse) and L follows
    box_length: float = 0.0
    phi: float = _SPEC_DEFAULTS.phi
    strain_rate: float = _SPEC_DEFAULTS.strain_rate
    strain: float = _SPEC_DEFAULTS.strain
    record_every: float = _SPEC_DEFAULTS.record_every
    transient: float = _SPEC_DEFAULTS.transient
    dt: float = _SPEC_DEFAULTS.dt
    dissipation: str = _SPEC_DEFAULTS.dissipation
    contact_law: str = _SPEC_DEFAULTS.contact_law
    seed: int = _SPEC_DEFAULTS.seed
    seeds: int = 1                  # runs per system (seeds seed … seed + seeds − 1), pooled
    seeds_broadest: int = 0         # runs of the α = 10 system (0: as seeds)
    background_drag: float = _SPEC_DEFAULTS.background_drag
    solver_tolerance: float = _SPEC_DEFAULTS.solver_tolerance
    preconditioner: str = _SPEC_DEFAULTS.preconditioner
    # analysis
    window: float = 0.005           # strain window Δγ of the nonaffine displacement
    r_max: float = 40.0             # largest distance from a reference disk (far field ends here)
    far_offset: float = 6.0         # far field starts at r = R_i + far_offset
    field_extent: float = 10.0      # Cartesian flow field covers |x|, |y| < field_extent
    field_bin: float = 0.5          # Cartesian bin side of the flow fields
    radial_bin: float = 0.5         # radial bin width of the polar fields
    angular_bins: int = 36          # angular bins of the polar fields
    size_bins: int = 12             # radius bins of the per-size curves (log-spaced)
    n_blocks: int = 10              # strain blocks of the jackknife errors
    # flow fields (Figs. 1b-4, A2, R*): "absolute" nonaffine displacements of the neighbours
    # (the paper's text) or "relative" to the reference disk's own (its Fig. 3 caption);
    # docs/paper.md, "Flow-field frame"
    flow_frame: str = "absolute"
    # energy (polyshear.paper.energy, Fig. 5): φ_c from jamming_seeds packings of jamming_n
    # disks; the second set of runs at φ = φ_c + jamming_distance (0.075: the paper's 0.93
    # minus the middle of its quoted φ_c = 0.84-0.86); per-disk dissipation on disk_frames frames
    jamming_n: int = 1024
    jamming_seeds: int = 4
    jamming_distance: float = 0.075
    disk_frames: int = 20
    # trade study (α = 10): one knob at a time around the preset's own setting
    trade_dt: tuple = (0.05, 0.1, 0.2, 0.4)
    trade_n: tuple = (1700, 2500, 5000)
    trade_strain: tuple = (2.5, 5.0, 10.0)
    trade_tolerance: tuple = (1e-8, 1e-6, 1e-4, 1e-3)
    trade_seeds: int = 4            # independent runs pooled (seeds 0 .. trade_seeds-1)
    # analysis knobs, on the preset's own α = 10 run (empty: r_max × (1/2, 3/4, 1) and
    # far_offset × (2/3, 1, 4/3)); the paper says its results are "not sensitive to this
    # choice of averaging region", and a shorter reach is the analysis's cheapest speed-up
    trade_r_max: tuple = ()
    trade_far_offset: tuple = ()
    # paired windows (polyshear.paired): the same recorded states re-run under each value
    paired_dt: tuple = (0.05, 0.1, 0.2, 0.4, 0.8)
    # the reference's 1e-6 is >= 27x closer to an exact solve than the smallest change the
    # tables measure, at half the cost of 1e-8 (docs/paper.md, "The trade study")
    paired_tolerance: tuple = (1e-6, 1e-4, 1e-3)
    paired_windows: int = 30

    def spec(self, system: System | str, **changes) -> SimulationSpec:
        """The `SimulationSpec` of ``system`` under these settings (``changes`` override)."""
        system = SYSTEMS[system] if isinstance(system, str) else system
        kwargs = {k: getattr(self, k) for k in _SPEC_KEYS}
        if system.distribution == "bidisperse":
            kwargs["n"] = self.n_bidisperse
        if self.box_length > 0:
            kwargs["n"] = n_for_box(system.distribution, system.alpha, self.box_length, self.phi)
        kwargs.update(changes)
        return SimulationSpec(distribution=system.distribution, alpha=system.alpha, **kwargs)

    def run_seeds(self, system: System | str) -> list[int]:
        """The seeds of ``system``'s ensemble: ``seeds`` runs (``seeds_broadest`` at α = 10)."""
        name = system if isinstance(system, str) else system.name
        k = self.seeds_broadest if name == BROADEST and self.seeds_broadest > 0 else self.seeds
        return list(range(self.seed, self.seed + k))

    def r_max_values(self) -> tuple:
        """The trade study's reaches of the binning (``trade_r_max``, or those of r_max × (1/2,
        3/4, 1) that leave a far field and hold the Cartesian field: > far_offset, >= field_extent)."""
        return self.trade_r_max or tuple(r for r in (0.5 * self.r_max, 0.75 * self.r_max, self.r_max)
                                         if r > self.far_offset and r >= self.field_extent)

    def far_offset_values(self) -> tuple:
        """The trade study's far-field starts (``trade_far_offset``, or far_offset × (2/3, 1, 4/3))."""
        return self.trade_far_offset or tuple(self.far_offset * f for f in (2 / 3, 1.0, 4 / 3))

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}


PRESETS = {
    # full-run knobs limited to what fits in under an hour on 2 cores; dt and the tolerance
    # are measured over their whole range by the paired windows. dt 0.8: the largest whose
    # bias stays well under one run's errors (docs/paper.md, "The paper preset's time step")
    "paper": Settings(preset="paper", dt=0.8, trade_dt=(0.4, 0.8), trade_n=(1700, 2500, 5000),
                      trade_tolerance=(1e-6, 1e-4, 1e-3)),
    # the paper's runs as ensembles (docs/paper.md, "The ensemble preset"): paper-scale α = 10
    # runs scatter by 0.19 in R*, so 6 seeds give ±0.1 between runs with room to spare, and
    # every system a between-run error; dt stays 0.4, as pooled errors are smaller (the
    # same section)
    "ensemble": Settings(preset="ensemble", seeds=6, trade_dt=(0.2, 0.4),
                         trade_n=(1700, 2500, 5000), trade_tolerance=(1e-6, 1e-4, 1e-3)),
    # all figures in a few minutes on 2 cores: small boxes, a faster (still slow) rate,
    # short runs; r_max limited by the half box side
    "quick": Settings(
        preset="quick", n=800, n_bidisperse=991, jamming_n=256, strain_rate=1e-3, strain=2.2, transient=0.2,
        r_max=20.0, far_offset=6.0, field_extent=8.0, size_bins=10,
        trade_dt=(0.05, 0.1, 0.2, 0.4), trade_n=(450, 800, 1600), trade_strain=(1.2, 2.2, 4.2),
        trade_tolerance=(1e-8, 1e-6, 1e-4, 1e-3), trade_seeds=3,
    ),
}


def _parse(name: str, text: str, default):
    """``text`` read with the type of ``default`` (tuples: comma-separated)."""
    try:
        if isinstance(default, tuple):
            kind = type(default[0]) if default else float
            items = tuple(_parse(name, part.strip(), kind()) for part in text.split(",") if part.strip())
            if not items:
                raise ValueError
            return items
        if isinstance(default, bool):
            raise ValueError
        if isinstance(default, int):
            value = float(text)
            if value != int(value):
                raise ValueError
            return int(value)
        if isinstance(default, float):
            value = float(text)
            if not math.isfinite(value):
                raise ValueError
            return value
        return text
    except ValueError:
        raise InputError(f"--set {name}={text!r}: expected {type(default).__name__}") from None


def resolve(preset: str, overrides: list[str] | tuple[str, ...] = ()) -> Settings:
    """The settings of ``preset`` with ``key=value`` overrides applied and validated."""
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r} (choose from {', '.join(PRESETS)})")
    base = PRESETS[preset]
    fields = {f.name for f in dataclasses.fields(Settings)} - {"preset"}
    changes = {}
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep:
            raise InputError(f"--set {item!r}: expected key=value")
        if key not in fields:
            raise InputError(f"--set {key}: unknown key (known: {', '.join(sorted(fields))})")
        changes[key] = _parse(key, text.strip(), getattr(base, key))
    if "n" in changes and "n_bidisperse" not in changes:
        changes["n_bidisperse"] = round(changes["n"] * BIDISPERSE_PER_EXPONENTIAL)
    settings = dataclasses.replace(base, **changes)
    validate(settings)
    return settings


def validate(s: Settings) -> None:
    """Raise `InputError` naming the first bad value."""
    if s.source not in SOURCES:
        raise InputError(f"unknown source {s.source!r} (choose from {', '.join(SOURCES)})")
    for system in SYSTEMS.values():
        s.spec(system)  # SimulationSpec validates the simulation keys
    for name in ("window", "r_max", "far_offset", "field_extent", "field_bin", "radial_bin"):
        if getattr(s, name) <= 0:
            raise InputError(f"{name} must be > 0 (got {getattr(s, name)})")
    if not 0 < s.jamming_distance < 0.12:
        raise InputError(f"jamming_distance must be in (0, 0.12) (φ_c + it stays below 1; got {s.jamming_distance})")
    for name, low in (("jamming_n", 16), ("jamming_seeds", 1), ("disk_frames", 2)):
        if getattr(s, name) < low:
            raise InputError(f"{name} must be >= {low} (got {getattr(s, name)})")
    if s.flow_frame not in FLOW_FRAMES:
        raise InputError(f"flow_frame must be one of {', '.join(FLOW_FRAMES)} (got {s.flow_frame!r})")
    if s.box_length < 0:
        raise InputError(f"box_length must be >= 0 (0: N fixed) (got {s.box_length})")
    if s.seeds_broadest < 0:
        raise InputError(f"seeds_broadest must be >= 0 (got {s.seeds_broadest})")
    for name in ("angular_bins", "size_bins", "trade_seeds", "n_blocks", "paired_windows", "seeds"):
        if getattr(s, name) < 1:
            raise InputError(f"{name} must be >= 1 (got {getattr(s, name)})")
    if s.angular_bins < 4:
        raise InputError(f"angular_bins must be >= 4 to resolve cos 2θ (got {s.angular_bins})")
    ratio = s.window / s.record_every
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise InputError(f"window {s.window} must be a whole multiple of record_every {s.record_every}")
    if s.r_max <= s.far_offset:
        raise InputError(f"r_max {s.r_max} must exceed far_offset {s.far_offset}")
    for name in SYSTEMS:
        _check_reach(s, s.spec(name))
    for dt in s.trade_dt:
        s.spec(BROADEST, dt=dt)
    for n in s.trade_n:
        _check_reach(s, s.spec(BROADEST, n=n))
    for strain in s.trade_strain:
        s.spec(BROADEST, strain=strain)
    for r_max in s.r_max_values():
        if r_max <= s.far_offset or r_max < s.field_extent:
            raise InputError(f"trade_r_max {r_max:g} must exceed far_offset {s.far_offset:g} and reach "
                             f"field_extent {s.field_extent:g}")
        _check_reach(dataclasses.replace(s, r_max=r_max), s.spec(BROADEST))
    for offset in s.far_offset_values():
        if not 0 <= offset < s.r_max:
            raise InputError(f"trade_far_offset {offset:g} must be in [0, r_max = {s.r_max:g})")
    for tol in (*s.trade_tolerance, *s.paired_tolerance):
        s.spec(BROADEST, solver_tolerance=tol)
    for dt in s.paired_dt:
        s.spec(BROADEST, dt=dt)
    if s.paired_windows < 2:
        raise InputError(f"paired_windows must be >= 2 (got {s.paired_windows})")


def n_for_box(distribution: str, alpha: float, box_length: float, phi: float) -> int:
    """Disks that fill a box of side ``box_length`` (⟨R⟩) to ``phi`` at the distribution's ⟨R²⟩
    (the inverse of `expected_box`; a sample's box differs by its own ⟨R²⟩, a few per cent at most)."""
    mean_r2 = sizes.moments(distribution, alpha)["mean_r2"]
    return max(1, round(phi * box_length**2 / (math.pi * mean_r2)))


def expected_box(spec: SimulationSpec) -> float:
    """Box side for the distribution's mean ⟨R²⟩ (a sample differs by a few per cent at most)."""
    mean_r2 = sizes.moments(spec.distribution, spec.alpha)["mean_r2"]
    return math.sqrt(math.pi * spec.n * mean_r2 / spec.phi)


def _check_reach(s: Settings, spec: SimulationSpec) -> None:
    """The flow fields reach max(r_max, field_extent √2); that must fit in half the box."""
    reach = max(s.r_max, s.field_extent * math.sqrt(2.0))
    half = 0.5 * expected_box(spec) * 0.97  # margin for the sample's own ⟨R²⟩
    if reach > half:
        who = spec.distribution if spec.distribution == "bidisperse" else f"alpha={spec.alpha:g}"
        raise InputError(f"r_max/field_extent reach {reach:g} exceeds half the box ({half:.3g}) of the "
                         f"{who} system with n={spec.n}: lower r_max or field_extent, or raise n")
