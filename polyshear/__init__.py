"""polyshear: sheared dense polydisperse 2D disk packings and size-resolved nonaffine motion.

Simulate with ``python -m polyshear simulate`` (or `polyshear.simulate.run_simulation`),
analyse with ``python -m polyshear analyze`` (or the ``ds.polyshear`` accessor), and
regenerate the paper with ``python -m polyshear.paper``.

The names below are loaded on first use (PEP 562), so ``import polyshear.box`` (or any
other submodule) loads only what that module imports, not xarray and netCDF4. The
``ds.polyshear`` accessor is registered by importing `polyshear.analysis` (or any of its
modules) or on first use of `polyshear.open_trajectory`.
"""

from polyshear import kernel_cache as _kernel_cache
from polyshear.version import __version__

_kernel_cache.refresh()  # before any kernel module loads its cached code

__all__ = ["InputError", "SimulationSpec", "__version__", "open_trajectory"]
_SUBMODULES = ("analysis", "box", "export", "paired", "plots", "schema", "simulate", "sizes", "spec", "trajectory", "validate")


def __getattr__(name):
    if name == "InputError":
        from polyshear.errors import InputError as value
    elif name == "SimulationSpec":
        from polyshear.spec import SimulationSpec as value
    elif name == "open_trajectory":
        from polyshear.analysis import accessor  # noqa: F401  (a trajectory opened here has ds.polyshear)
        from polyshear.trajectory import open_trajectory as value
    elif name in _SUBMODULES:  # `import polyshear; polyshear.simulate.run_simulation(...)` works
        import importlib

        value = importlib.import_module(f"polyshear.{name}")
    else:
        raise AttributeError(f"module 'polyshear' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted({*globals(), *__all__})
