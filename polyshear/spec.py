"""One validated parameter set for a simulation; the defaults are the paper's.

Units: lengths in <R>, forces in k, time in τ = b<R>/k (Durian law). ``n`` and ``phi``
are inputs and the box side follows from them (``box_length``): the paper's
"L/<R> = 100" and "N = 2500" are not exactly consistent, so N wins.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from polyshear import sizes
from polyshear.errors import InputError

DISSIPATIONS = ("contact", "mean-field")
CONTACT_LAWS = ("durian", "harmonic")
PRECONDITIONERS = ("jacobi", "two-level", "gauss-seidel")
# values of fields added after files were first written, for files that lack them
LEGACY_ATTRS = {"preconditioner": "jacobi"}
MAX_SEED = 2**63  # a NetCDF attribute holds a signed 64-bit integer


@dataclass(frozen=True)
class SimulationSpec:
    distribution: str = "exponential"
    alpha: float = 10.0
    n: int = 2500
    phi: float = 0.93
    strain_rate: float = 1e-4
    strain: float = 10.0
    record_every: float = 0.005
    transient: float = 0.2
    # integration step (τ): well inside both models' stability limits, and what it changes
    # is far below a run's statistical error (docs/performance.md, "Time step and stability")
    dt: float = 0.4
    dissipation: str = "contact"
    contact_law: str = "durian"
    seed: int = 0
    # contact model: background drag b0 toward the imposed flow, in units of the contact drag
    # b; small, so that the paper's relative-velocity dissipation dominates, at no cost to the
    # solve (docs/performance.md, "Background drag")
    background_drag: float = 0.01
    # contact model: relative residual at which the velocity solve stops; 1e-3 (1e-4 before
    # 0.3) changes the outputs by about their paired noise at half the cost
    # (docs/performance.md, "Tolerance")
    solver_tolerance: float = 1e-3
    # contact model: preconditioner of the velocity solve (polyshear.solve), "gauss-seidel",
    # "two-level" or "jacobi"; it changes the bits of a run, not its physics beyond the
    # tolerance, and Gauss–Seidel is the fastest (docs/performance.md, "Preconditioners")
    preconditioner: str = "gauss-seidel"

    def __post_init__(self) -> None:
        validate(self)

    def replace(self, **changes) -> "SimulationSpec":
        return dataclasses.replace(self, **changes)

    def to_attrs(self) -> dict:
        """Parameters as NetCDF global attributes (names as in the dataclass)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_attrs(cls, attrs: dict) -> "SimulationSpec":
        attrs = {**LEGACY_ATTRS, **attrs}
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name in attrs:
                value = attrs[f.name]
                kwargs[f.name] = type(f.default)(value.item() if hasattr(value, "item") else value)
        return cls(**kwargs)

    @property
    def n_frames(self) -> int:
        """Frames at strain transient, transient + record_every, ... <= strain."""
        return int(math.floor((self.strain - self.transient) / self.record_every + 1e-9)) + 1

    @property
    def steps_per_frame(self) -> int:
        """Integration steps between frames: the fewest with a step no longer than ``dt``."""
        return max(1, math.ceil(self.record_every / (self.strain_rate * self.dt) - 1e-9))

    @property
    def dt_used(self) -> float:
        """The step actually taken (<= dt) so that a whole number of steps spans a frame."""
        return self.record_every / (self.strain_rate * self.steps_per_frame)

    @property
    def strain_per_step(self) -> float:
        return self.strain_rate * self.dt_used

    @property
    def transient_steps(self) -> int:
        """Steps from the start of shear (strain 0) to the first frame."""
        return round(self.transient / self.strain_per_step)

    def frame_step(self, k: int) -> int:
        """Step count (from the start of shear) of frame k; its strain is step × strain_per_step."""
        return self.transient_steps + k * self.steps_per_frame

    def box_length(self, radii) -> float:
        """Square box side L with Σ π R² / L² = φ for these radii."""
        import numpy as np

        return float(math.sqrt(np.pi * np.sum(np.asarray(radii) ** 2) / self.phi))


def _finite(name: str, value) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number (got {value!r})") from None
    if not math.isfinite(value):
        raise InputError(f"{name} must be finite (got {value})")
    return value


def validate(spec: SimulationSpec) -> None:
    """Raise `InputError` naming the first bad parameter."""
    for f in dataclasses.fields(spec):
        if f.type in ("float", float):
            _finite(f.name, getattr(spec, f.name))
    sizes.check_distribution(spec.distribution, spec.alpha)
    if isinstance(spec.n, bool) or int(spec.n) != spec.n or spec.n < 2:
        raise InputError(f"n must be an integer >= 2 (got {spec.n})")
    if not 0.0 < spec.phi < 1.0:
        raise InputError(f"phi must lie strictly between 0 and 1 (got {spec.phi})")
    if spec.strain_rate <= 0:
        raise InputError(f"strain_rate must be > 0 (got {spec.strain_rate})")
    if spec.dt <= 0:
        raise InputError(f"dt must be > 0 (got {spec.dt})")
    if spec.transient < 0:
        raise InputError(f"transient must be >= 0 (got {spec.transient})")
    if spec.record_every <= 0:
        raise InputError(f"record_every must be > 0 (got {spec.record_every})")
    if spec.strain <= spec.transient:
        raise InputError(f"strain must exceed transient (got strain {spec.strain} <= transient {spec.transient})")
    if spec.dissipation not in DISSIPATIONS:
        raise InputError(f"unknown dissipation {spec.dissipation!r} (choose from {', '.join(DISSIPATIONS)})")
    if spec.contact_law not in CONTACT_LAWS:
        raise InputError(f"unknown contact_law {spec.contact_law!r} (choose from {', '.join(CONTACT_LAWS)})")
    if isinstance(spec.seed, bool) or int(spec.seed) != spec.seed or not 0 <= spec.seed < MAX_SEED:
        raise InputError(f"seed must be an integer in [0, 2**63) (got {spec.seed}): it is stored as a 64-bit attribute")
    if spec.background_drag <= 0:
        raise InputError(f"background_drag must be > 0 (got {spec.background_drag})")
    if not 0 < spec.solver_tolerance < 1:
        raise InputError(f"solver_tolerance must lie in (0, 1) (got {spec.solver_tolerance})")
    if spec.preconditioner not in PRECONDITIONERS:
        raise InputError(f"unknown preconditioner {spec.preconditioner!r} (choose from {', '.join(PRECONDITIONERS)})")
