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
    """Every parameter of one simulation, validated on construction; the defaults are the paper's.

    Units: lengths in the mean radius ⟨R⟩, forces in the spring constant k, time in
    τ = b⟨R⟩/k (b the contact drag). Frozen: make a variant with `replace`. Bad values
    raise `polyshear.InputError` naming the first one (`validate`).

    Parameters
    ----------
    distribution : {"exponential", "bidisperse"}
        Radius distribution (`polyshear.sizes`). Default ``"exponential"``: the paper's
        truncated exponential P(R) ∝ exp(−R/R_min) on [R_min, α R_min]; ``"bidisperse"``
        is its 50:50 mixture with radius ratio 1 : 1.4.
    alpha : float
        Size ratio R_max / R_min of the exponential distribution, ≥ 1 (unit 1; ignored
        for bidisperse). Default 10: the paper's broadest system, where β and R* ≈ 1.7
        are quoted.
    n : int
        Number of disks, ≥ 2. Default 2500: the paper's N for α = 10. The box side
        follows from ``n`` and ``phi`` (`box_length`), since the paper's N and
        "L/⟨R⟩ = 100" are not exactly consistent.
    phi : float
        Area fraction Σ π R² / L², in (0, 1) (unit 1). Default 0.93: the paper's, well
        above jamming.
    strain_rate : float
        Imposed shear rate γ̇ in 1/τ, > 0. Default 1e-4: the paper's γ̇τ, slow enough to
        be quasi-static.
    strain : float
        Total shear strain γ at the end of the run (unit 1), > ``transient``. Default 10:
        the paper shears to γ ≥ 10 for its statistics.
    record_every : float
        Strain Δγ between saved frames (unit 1), > 0. Default 0.005: the paper's window
        Δγ, so every window of the analyses is one frame interval.
    transient : float
        Strain sheared before the first frame and discarded (unit 1), ≥ 0. Default 0.2:
        the paper's (docs/statistics.md measures whether it is enough).
    dt : float
        Largest integration step in τ, > 0; the step taken, `dt_used`, is the largest
        ≤ ``dt`` that divides a frame interval. Default 0.4: well inside both models'
        stability limits, and what it changes is far below a run's statistical error
        (docs/performance.md, "Time step and stability").
    dissipation : {"contact", "mean-field"}
        Default ``"contact"``: the paper's viscous forces between contacting disks moving
        at different velocities (a sparse linear solve per step); ``"mean-field"`` is
        Durian's cheaper drag toward the imposed flow (docs/dissipation.md).
    contact_law : {"durian", "harmonic"}
        Repulsion of overlapping disks. Default ``"durian"``: force k·overlap/(R_i + R_j)
        (the bubble model's); ``"harmonic"``: k·overlap, as other codes use.
    seed : int
        Seed of the radii and the initial packing, in [0, 2**63) (stored as a 64-bit
        attribute). Default 0; independent runs of one system differ only in ``seed``.
    background_drag : float
        Contact model: drag b₀ toward the imposed flow in units of the contact drag b,
        > 0. Default 0.01: small, so that the paper's relative-velocity dissipation
        dominates, yet it keeps disks without contacts defined, at no cost to the solve
        (docs/performance.md, "Background drag").
    solver_tolerance : float
        Contact model: relative residual at which the velocity solve stops, in (0, 1).
        Default 1e-3 (1e-4 before 0.3): it changes the outputs by about their paired
        noise at half the cost (docs/performance.md, "Tolerance").
    preconditioner : {"gauss-seidel", "two-level", "jacobi"}
        Contact model: preconditioner of the velocity solve (`polyshear.solve`). Default
        ``"gauss-seidel"``, the fastest; it changes the bits of a run, not its physics
        beyond the tolerance (docs/performance.md, "Preconditioners").

    Examples
    --------
    >>> spec = SimulationSpec(n=300, strain=0.3, dissipation="mean-field")
    >>> spec.n_frames, spec.steps_per_frame
    (21, 125)
    """

    distribution: str = "exponential"
    alpha: float = 10.0
    n: int = 2500
    phi: float = 0.93
    strain_rate: float = 1e-4
    strain: float = 10.0
    record_every: float = 0.005
    transient: float = 0.2
    dt: float = 0.4
    dissipation: str = "contact"
    contact_law: str = "durian"
    seed: int = 0
    background_drag: float = 0.01
    solver_tolerance: float = 1e-3
    preconditioner: str = "gauss-seidel"

    def __post_init__(self) -> None:
        validate(self)

    def replace(self, **changes) -> "SimulationSpec":
        """A copy with some fields changed (validated like a new spec).

        Parameters
        ----------
        **changes
            Field names and their new values.

        Returns
        -------
        SimulationSpec
        """
        return dataclasses.replace(self, **changes)

    def to_attrs(self) -> dict:
        """Parameters as NetCDF global attributes.

        Returns
        -------
        dict
            Field name → value, for every field.
        """
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_attrs(cls, attrs: dict) -> "SimulationSpec":
        """The spec recorded in a trajectory's global attributes (the inverse of `to_attrs`).

        Parameters
        ----------
        attrs : dict
            Global attributes; other keys are ignored, fields added after a file was
            written take their ``LEGACY_ATTRS`` value, missing ones their default.

        Returns
        -------
        SimulationSpec
        """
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
        """Strain advanced by one step, ``strain_rate`` × `dt_used`."""
        return self.strain_rate * self.dt_used

    @property
    def transient_steps(self) -> int:
        """Steps from the start of shear (strain 0) to the first frame."""
        return round(self.transient / self.strain_per_step)

    def frame_step(self, k: int) -> int:
        """Step count (from the start of shear) of a frame.

        Parameters
        ----------
        k : int
            Frame index (0: the first frame, at strain ``transient``).

        Returns
        -------
        int
            Steps from strain 0; the frame's strain is this × `strain_per_step`.
        """
        return self.transient_steps + k * self.steps_per_frame

    def box_length(self, radii) -> float:
        """Square box side with the area fraction ``phi``.

        Parameters
        ----------
        radii : array_like
            Disk radii in ⟨R⟩.

        Returns
        -------
        float
            L (in ⟨R⟩) with Σ π R² / L² = φ.
        """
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
    """Raise `InputError` naming the first bad parameter.

    Parameters
    ----------
    spec : SimulationSpec
        The parameters to check (`SimulationSpec` calls this on construction).
    """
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
