"""The jamming point φ_c of a size distribution, by decompression and bisection in φ.

Protocol (`Protocol`, defaults in brackets; measured values: docs/dissipation.md):

1. A relaxed packing at ``phi_start`` [0.92] (`polyshear.packing.jammed_packing`: seeded
   radii with mean 1, uniform positions, FIRE to max|F| < 1e-9), which must be jammed.
2. Every trial at φ rescales the positions and the box of the last *jammed* configuration
   affinely to area fraction φ (L ∝ φ^(-1/2), radii unchanged) and relaxes it with the
   package's FIRE (`polyshear.packing.relax`) to max_i |F_i| < ``force_tolerance`` [1e-10 k].
3. The trial is jammed when its elastic energy per disk exceeds ``energy_threshold``
   [1e-14 k<R>]. A relaxed unjammed state has no overlaps beyond ~force_tolerance·σ, i.e.
   an energy of order force_tolerance²; a jammed one at φ − φ_c = 10⁻⁴ has overlaps of order
   10⁻⁴ σ and an energy per disk near 10⁻⁸, so the threshold separates the two by orders
   of magnitude on either side.
4. Bisection between ``phi_low`` [0.78] (which must relax unjammed) and ``phi_start``:
   each jammed trial becomes the new upper end and the configuration later trials start
   from, until the bracket is narrower than ``tolerance`` [1e-4]; φ_c is its midpoint.

This is the decompression jamming point of packings quenched at ``phi_start`` (as in
O'Hern et al., PRE 68, 011306 (2003), who bisect from a random state instead); it varies
from seed to seed, hence the ensemble (`jamming_ensemble`: mean and between-run standard error).

``python -m polyshear.jamming --distribution exponential --alpha 10 --n 500 --seeds 0 1 2``
prints φ_c per seed and its mean; bad parameters give one line and exit status 2.
"""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass

import numpy as np

from polyshear import neighbors
from polyshear.errors import InputError
from polyshear.forces import system_forces


@dataclass(frozen=True)
class Protocol:
    phi_start: float = 0.92
    phi_low: float = 0.78
    tolerance: float = 1e-4
    energy_threshold: float = 1e-14
    force_tolerance: float = 1e-10
    max_iterations: int = 2_000_000

    def __post_init__(self) -> None:
        for name in ("phi_start", "phi_low", "tolerance", "energy_threshold", "force_tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a finite number > 0 (got {value!r})")
        if not 0 < self.phi_low < self.phi_start < 1:
            raise InputError(f"need 0 < phi_low < phi_start < 1 (got phi_low={self.phi_low}, "
                             f"phi_start={self.phi_start})")
        if not self.tolerance < self.phi_start - self.phi_low:
            raise InputError(f"tolerance {self.tolerance} must be below phi_start - phi_low")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise InputError(f"max_iterations must be an integer >= 1 (got {self.max_iterations!r})")


def rescaled(positions, box_length, radii, phi):
    """Positions and box side rescaled affinely to area fraction ``phi`` (radii unchanged)."""
    new_length = math.sqrt(math.pi * float(np.sum(radii**2)) / phi)
    return np.ascontiguousarray(positions * (new_length / box_length)), new_length


def relaxed_energy(positions, radii, box_length, protocol, contact_law="durian", relax=None):
    """Relax ``positions`` in place (FIRE, or ``relax``) and return the energy per disk."""
    from polyshear import packing

    relax = relax or packing.relax
    neighbors.check_box(radii, box_length, neighbors.DEFAULT_SKIN)
    if relax(positions, radii, box_length, contact_law, protocol.force_tolerance, protocol.max_iterations) < 0:
        raise InputError(f"FIRE did not reach max|F| < {protocol.force_tolerance:g} in {protocol.max_iterations} "
                         f"iterations at phi={math.pi * np.sum(radii**2) / box_length**2:.6f}")
    return system_forces(positions, radii, box_length, 0.0, contact_law)[1]


def bisect(radii, positions, box_length, protocol=Protocol(), contact_law="durian", relax=None, energy=None):
    """φ_c of a packing (positions (N, 2) in a box of side ``box_length`` at ``protocol.phi_start``).

    ``relax``/``energy`` replace the package's FIRE and energy (the test reference does);
    returns (φ_c, list of (φ, energy per disk) of every trial).
    """
    energy = energy or (lambda p, r, L, law: relaxed_energy(p, r, L, protocol, law, relax))
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    jammed, length = np.array(positions, dtype=np.float64), float(box_length)
    trials = [(protocol.phi_start, energy(jammed, radii, length, contact_law))]
    if trials[0][1] <= protocol.energy_threshold:
        raise InputError(f"the packing at phi_start={protocol.phi_start} is not jammed "
                         f"(energy per disk {trials[0][1]:.3g}): raise phi_start")
    low, high = protocol.phi_low, protocol.phi_start
    trial, trial_length = rescaled(jammed, length, radii, low)
    trials.append((low, energy(trial, radii, trial_length, contact_law)))
    if trials[-1][1] > protocol.energy_threshold:
        raise InputError(f"the packing decompressed to phi_low={low} is still jammed: lower phi_low")
    while high - low > protocol.tolerance:
        mid = 0.5 * (low + high)
        trial, trial_length = rescaled(jammed, length, radii, mid)
        e = energy(trial, radii, trial_length, contact_law)
        trials.append((mid, e))
        if e > protocol.energy_threshold:
            high, jammed, length = mid, trial, trial_length
        else:
            low = mid
    return 0.5 * (low + high), trials


def jamming_point(distribution="exponential", alpha=10.0, n=500, seed=0, protocol=Protocol(), contact_law="durian"):
    """φ_c of one seeded packing of this distribution (module doc); returns (φ_c, trials)."""
    from polyshear.packing import jammed_packing
    from polyshear.spec import SimulationSpec

    spec = SimulationSpec(distribution=distribution, alpha=float(alpha), n=int(n), phi=protocol.phi_start,
                          seed=int(seed), contact_law=contact_law)
    radii, positions, box_length = jammed_packing(spec)
    return bisect(radii, positions, box_length, protocol, contact_law)


def jamming_ensemble(seeds, **kwargs):
    """(φ_c per seed (k,), mean, between-run standard error (NaN for one seed))."""
    seeds = list(seeds)
    if not seeds:
        raise InputError("at least one seed is needed")
    values = np.array([jamming_point(seed=s, **kwargs)[0] for s in seeds])
    error = values.std(ddof=1) / math.sqrt(len(values)) if len(values) > 1 else math.nan
    return values, float(values.mean()), float(error)


def main(argv=None) -> int:
    from polyshear.cli import _Parser, run_guarded
    from polyshear.sizes import DISTRIBUTIONS

    parser = _Parser(prog="python -m polyshear.jamming", description="jamming point phi_c by decompression")
    parser.add_argument("--distribution", choices=DISTRIBUTIONS, default="exponential")
    parser.add_argument("--alpha", type=float, default=10.0)
    parser.add_argument("--n", type=int, default=500)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--contact-law", choices=("durian", "harmonic"), default="durian")
    defaults = Protocol()
    for name, value in asdict(defaults).items():
        parser.add_argument(f"--{name.replace('_', '-')}", dest=name, type=type(value), default=value)
    args = parser.parse_args(argv)

    def run(args):
        protocol = Protocol(**{name: getattr(args, name) for name in asdict(defaults)})
        values, mean, error = jamming_ensemble(args.seeds, distribution=args.distribution, alpha=args.alpha, n=args.n,
                                               protocol=protocol, contact_law=args.contact_law)
        for seed, value in zip(args.seeds, values):
            print(f"seed {seed}: phi_c = {value:.5f}")
        print(f"phi_c = {mean:.5f} +- {error:.5f} (between-run standard error, {len(values)} seeds)")
        return 0

    return run_guarded(run, args, parser.prog)


if __name__ == "__main__":
    sys.exit(main())
