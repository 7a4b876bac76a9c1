"""The jamming point protocol (polyshear.jamming) against a slow brute-force reference."""

import math
import subprocess
import sys

import numpy as np
import pytest

from polyshear import jamming
from polyshear.errors import InputError
from polyshear.packing import jammed_packing
from polyshear.spec import SimulationSpec

SMALL = dict(distribution="bidisperse", n=24, seed=1)
PROTOCOL = jamming.Protocol(phi_start=0.92, phi_low=0.78, tolerance=5e-4)


def dense_forces(positions, radii, box_length):
    """Durian forces (N, 2) and energy per disk over all N² pairs, nearest image by rounding."""
    sep = positions[:, None, :] - positions[None, :, :]
    sep -= box_length * np.round(sep / box_length)
    d = np.sqrt(np.sum(sep**2, axis=-1))
    sigma = radii[:, None] + radii[None, :]
    np.fill_diagonal(d, np.inf)
    overlap = np.clip(sigma - d, 0.0, None)
    forces = np.sum((overlap / (sigma * d))[..., None] * sep, axis=1)
    return forces, 0.25 * np.sum(overlap**2 / sigma) / len(radii)


def dense_fire(positions, radii, box_length, tolerance, max_iterations=2_000_000):
    """FIRE (Bitzek et al. 2006) with the parameters of polyshear.packing, on dense forces."""
    x = positions.copy()
    v = np.zeros_like(x)
    dt, alpha, positive = 0.05, 0.1, 0
    for _ in range(max_iterations):
        f, _ = dense_forces(x, radii, box_length)
        if np.max(np.sum(f**2, axis=1)) < tolerance**2:
            return x
        if np.sum(f * v) > 0.0:
            v = (1 - alpha) * v + alpha * math.sqrt(np.sum(v**2) / np.sum(f**2)) * f
            if positive > 5:
                dt, alpha = min(1.1 * dt, 0.5), 0.99 * alpha
            positive += 1
        else:
            v[:] = 0.0
            dt, alpha, positive = 0.5 * dt, 0.1, 0
        v += dt * f
        fastest = math.sqrt(np.max(np.sum(v**2, axis=1)))
        x = np.mod(x + (dt if fastest * dt <= 0.1 else 0.1 / fastest) * v, box_length)
    raise AssertionError("reference FIRE did not converge")


def reference_phi_c(radii, positions, box_length, protocol):
    """The protocol of polyshear.jamming written out again: decompress, relax, bisect."""
    area = math.pi * np.sum(radii**2)

    def energy_at(config, length, phi):
        new_length = math.sqrt(area / phi)
        relaxed = dense_fire(config * (new_length / length), radii, new_length, protocol.force_tolerance)
        return relaxed, new_length, dense_forces(relaxed, radii, new_length)[1]

    config, length, e = energy_at(positions, box_length, protocol.phi_start)
    assert e > protocol.energy_threshold
    assert energy_at(config, length, protocol.phi_low)[2] <= protocol.energy_threshold
    low, high = protocol.phi_low, protocol.phi_start
    while high - low > protocol.tolerance:
        mid = 0.5 * (low + high)
        trial, trial_length, e = energy_at(config, length, mid)
        if e > protocol.energy_threshold:
            high, config, length = mid, trial, trial_length
        else:
            low = mid
    return 0.5 * (low + high)


def test_phi_c_agrees_with_the_brute_force_reference():
    radii, positions, box_length = jammed_packing(SimulationSpec(phi=PROTOCOL.phi_start, **SMALL))
    phi_c, trials = jamming.bisect(radii, positions, box_length, PROTOCOL)
    expected = reference_phi_c(radii, positions, box_length, PROTOCOL)
    assert abs(phi_c - expected) <= PROTOCOL.tolerance
    assert 0.78 < phi_c < 0.9
    # the threshold separates the trials by orders of magnitude on both sides
    energies = np.array([e for _, e in trials])
    assert np.all((energies < 1e-4 * PROTOCOL.energy_threshold) | (energies > 1e4 * PROTOCOL.energy_threshold))


def test_jammed_trials_lie_above_unjammed_ones():
    _, trials = jamming.jamming_point(**SMALL, protocol=PROTOCOL)
    jammed = [phi for phi, e in trials if e > PROTOCOL.energy_threshold]
    free = [phi for phi, e in trials if e <= PROTOCOL.energy_threshold]
    assert min(jammed) > max(free) and min(jammed) - max(free) <= PROTOCOL.tolerance


def test_ensemble_gives_a_between_run_error():
    values, mean, error = jamming.jamming_ensemble([1, 2, 3], distribution="bidisperse", n=24, protocol=PROTOCOL)
    assert values.shape == (3,) and mean == pytest.approx(values.mean())
    assert error == pytest.approx(values.std(ddof=1) / math.sqrt(3)) and error > 0


@pytest.mark.parametrize("changes, message", [
    (dict(phi_low=0.95), "phi_low < phi_start"),
    (dict(phi_start=1.2), "phi_low < phi_start"),
    (dict(tolerance=0.0), "tolerance must be"),
    (dict(tolerance=0.5), "below phi_start - phi_low"),
    (dict(energy_threshold=float("nan")), "energy_threshold"),
    (dict(max_iterations=0), "max_iterations"),
])
def test_bad_protocols_are_refused(changes, message):
    with pytest.raises(InputError, match=message):
        jamming.Protocol(**changes)


def test_a_phi_start_below_jamming_is_refused():
    with pytest.raises(InputError, match="not jammed"):
        jamming.jamming_point(**SMALL, protocol=jamming.Protocol(phi_start=0.8, phi_low=0.7))


@pytest.mark.parametrize("args", [["--phi-low", "0.95"], ["--tolerance", "-1"], ["--n", "3"], ["--seeds"]])
def test_command_line_refuses_bad_parameters_with_one_line_and_status_2(args):
    done = subprocess.run([sys.executable, "-m", "polyshear.jamming", "--distribution", "bidisperse", *args],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "error" in done.stderr


def test_command_line_prints_phi_c():
    done = subprocess.run([sys.executable, "-m", "polyshear.jamming", "--distribution", "bidisperse", "--n", "24",
                           "--seeds", "1", "2", "--tolerance", "0.001"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "phi_c = 0.8" in done.stdout.splitlines()[-1]
