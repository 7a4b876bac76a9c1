"""polyshear: sheared dense polydisperse 2D disk packings and size-resolved nonaffine motion.

Simulate with ``python -m polyshear simulate`` (or `polyshear.simulate.run_simulation`),
analyse with ``python -m polyshear analyze`` (or the ``ds.polyshear`` accessor), and
regenerate the paper with ``python -m polyshear.paper``.
"""

import sys

try:  # numpy, xarray and numba load for seconds: Ctrl-C then, under python -m polyshear, is one line
    from polyshear.version import __version__
    from polyshear.errors import InputError
    from polyshear.spec import SimulationSpec
    from polyshear.trajectory import open_trajectory
    from polyshear.analysis import accessor as _accessor  # noqa: F401  (registers ds.polyshear)
except KeyboardInterrupt:
    if sys.argv[:1] != ["-m"]:  # runpy sets argv[0] to "-m" while it imports the package to run
        raise
    print("python -m polyshear: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

__all__ = ["InputError", "SimulationSpec", "__version__", "open_trajectory"]
