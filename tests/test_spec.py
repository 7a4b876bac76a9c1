import math

import pytest

from polyshear.errors import InputError
from polyshear.spec import SimulationSpec


def test_defaults_are_the_papers():
    s = SimulationSpec()
    assert (s.alpha, s.phi, s.strain_rate, s.strain, s.record_every, s.transient) == (10.0, 0.93, 1e-4, 10.0, 0.005, 0.2)
    assert s.n_frames == 1961


@pytest.mark.parametrize(
    "change, word",
    [
        (dict(alpha=0.9), "alpha"), (dict(phi=0.0), "phi"), (dict(phi=1.0), "phi"), (dict(n=1), "n must"),
        (dict(dt=0.0), "dt"), (dict(dt=-1.0), "dt"), (dict(strain_rate=0.0), "strain_rate"),
        (dict(strain_rate=-1e-4), "strain_rate"), (dict(strain=0.1), "strain must exceed"),
        (dict(phi=math.nan), "phi"), (dict(dt=math.nan), "dt"), (dict(dissipation="viscous"), "dissipation"),
        (dict(contact_law="hertz"), "contact_law"), (dict(seed=-1), "seed"), (dict(n=2.5), "n must"),
    ],
)
def test_bad_parameters_name_themselves(change, word):
    with pytest.raises(InputError, match=word):
        SimulationSpec(**change)


def test_attrs_round_trip():
    s = SimulationSpec(alpha=3.0, n=100, dissipation="mean-field", seed=7, preconditioner="two-level")
    assert SimulationSpec.from_attrs(s.to_attrs()) == s


def test_files_from_before_the_preconditioner_field_read_as_jacobi():
    attrs = SimulationSpec(alpha=3.0, n=100, preconditioner="two-level").to_attrs()
    del attrs["preconditioner"]
    assert SimulationSpec.from_attrs(attrs).preconditioner == "jacobi"


def test_box_length_gives_phi():
    import numpy as np

    r = np.full(100, 1.0)
    s = SimulationSpec(phi=0.5)
    assert np.pi * 100 / s.box_length(r) ** 2 == pytest.approx(0.5)
