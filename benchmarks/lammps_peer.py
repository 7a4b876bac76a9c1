"""LAMMPS as a peer for the mean-field + harmonic system (DESIGN §4); never a runtime dependency.

Install into the venv: ``pip install lammps mpich``; libmpi is found through
``LD_LIBRARY_PATH=<venv>/lib`` (set it before Python starts; `run_lammps` checks).

The same dynamics as polyshear's ``mean-field`` / ``harmonic`` model:
- ``pair_style granular`` with ``hooke k_n 0`` (no damping) and no tangential force:
  F = k·overlap along the line of centres, k = 1;
- ``fix brownian`` with ``rng none`` and ``gamma_t 1``: dr = F dt / γ_t, the overdamped
  step with b = 1 (no noise);
- ``fix deform 1 xy erate γ̇ remap x``: the box tilt grows as γ̇ t L and positions are
  remapped affinely each step, i.e. u = γ̇ y x̂ with the Lees–Edwards image offset xy;
- ``neighbor 0.5 multi`` (size-aware binning), ``dt 0.1``, 2D.
`compare_trajectories` runs both codes from the same packing and reports the largest
position difference, which checks that the two systems really are the same.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np


def write_data(path: Path, radii: np.ndarray, positions: np.ndarray, box_length: float, tilt: float = 0.0) -> None:
    """A LAMMPS data file (atom_style sphere: id type diameter density x y z), triclinic box."""
    lines = ["polyshear packing", "", f"{len(radii)} atoms", "1 atom types", "",
             f"0 {float(box_length)!r} xlo xhi", f"0 {float(box_length)!r} ylo yhi", "-0.5 0.5 zlo zhi",
             f"{float(tilt)!r} 0 0 xy xz yz", "", "Atoms # sphere", ""]
    for k, (r, (x, y)) in enumerate(zip(radii, positions), start=1):
        lines.append(f"{k} 1 {float(2 * r)!r} 1.0 {float(x)!r} {float(y)!r} 0.0")
    path.write_text("\n".join(lines) + "\n")


def _lammps(data_path: Path, strain_rate: float, dt: float):
    venv_lib = str(Path(sys.prefix) / "lib")
    if venv_lib not in os.environ.get("LD_LIBRARY_PATH", ""):
        raise RuntimeError(f"set LD_LIBRARY_PATH={venv_lib} so that LAMMPS finds libmpi")
    from lammps import lammps

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    for command in [
        "units lj",
        "dimension 2",
        "atom_style sphere",
        "boundary p p p",
        "comm_modify vel yes",
        f"read_data {data_path}",
        "pair_style granular",
        "pair_coeff * * hooke 1.0 0.0 tangential linear_nohistory 0.0 0.0",
        "neighbor 0.5 multi",
        "neigh_modify every 1 delay 0 check yes",
        "fix move all brownian 1.0 1 rng none gamma_t 1.0",
        f"fix shear all deform 1 xy erate {strain_rate!r} remap x",
        "fix flat all enforce2d",
        f"timestep {dt!r}",
        "thermo 0",
    ]:
        lmp.command(command)
    return lmp


def run_lammps(radii, positions, box_length, n_steps: int, strain_rate=1e-4, dt=0.1, workdir=Path("/tmp")):
    """(CPU seconds per step of this thread, wall seconds per step, final positions) of LAMMPS on
    this packing, after a short warm-up (LAMMPS runs in this thread through its library)."""
    data = Path(workdir) / "polyshear_lammps.data"
    write_data(data, radii, positions, box_length)
    lmp = _lammps(data, strain_rate, dt)
    lmp.command("run 10")
    cpu, wall = time.thread_time(), time.perf_counter()
    lmp.command(f"run {n_steps}")
    cpu, wall = (time.thread_time() - cpu) / n_steps, (time.perf_counter() - wall) / n_steps
    final = _positions(lmp)
    lmp.close()
    return cpu, wall, final


def _positions(lmp) -> np.ndarray:
    """(N, 2) positions in atom-id order (gather_atoms sorts by id)."""
    n = lmp.get_natoms()
    return np.array(lmp.gather_atoms("x", 1, 3)).reshape(n, 3)[:, :2]


def trajectory_difference(radii, positions, box_length, n_steps: int, strain_rate=1e-4, dt=0.1):
    """Largest |Δr| between LAMMPS and polyshear (mean-field, harmonic) after ``n_steps``."""
    from polyshear import box
    from polyshear.dynamics import Integrator, State
    from polyshear.spec import SimulationSpec

    data = Path("/tmp") / "polyshear_lammps_check.data"
    write_data(data, radii, positions, box_length)
    lmp = _lammps(data, strain_rate, dt)
    lmp.command(f"run {n_steps}")
    theirs = _positions(lmp)
    tilt = lmp.extract_box()[2]
    lmp.close()

    spec = SimulationSpec(n=len(radii), dissipation="mean-field", contact_law="harmonic", strain_rate=strain_rate,
                          dt=dt, record_every=strain_rate * dt * 10)
    assert spec.dt_used == dt
    state = State.at_rest(positions)
    Integrator(spec, radii, box_length).advance(state, n_steps)
    shift = box.offset(n_steps * spec.strain_per_step, box_length)
    diff = np.array([box.minimum_image(a[0] - b[0], a[1] - b[1], box_length, shift)
                     for a, b in zip(state.positions, theirs)])
    moved = box.unwrap(state.positions, state.images, box_length, shift) - positions
    moved[:, 0] -= n_steps * spec.strain_per_step * positions[:, 1]  # nonaffine part
    return dict(max_difference=float(np.abs(diff).max()), rms_difference=float(np.sqrt(np.mean(diff**2))),
                max_nonaffine=float(np.abs(moved).max()), rms_nonaffine=float(np.sqrt(np.mean(moved**2))),
                lammps_tilt=float(tilt), polyshear_offset=float(shift))
