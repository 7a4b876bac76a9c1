"""polyshear: sheared dense polydisperse 2D disk packings and size-resolved nonaffine motion.

Simulate with ``python -m polyshear simulate`` (or `polyshear.simulate.run_simulation`),
analyse with ``python -m polyshear analyze`` (or the ``ds.polyshear`` accessor), and
regenerate the paper with ``python -m polyshear.paper``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("polyshear")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from polyshear.errors import InputError  # noqa: E402
from polyshear.spec import SimulationSpec  # noqa: E402
from polyshear.trajectory import open_trajectory  # noqa: E402
from polyshear.analysis import accessor as _accessor  # noqa: E402,F401  (registers ds.polyshear)

__all__ = ["InputError", "SimulationSpec", "__version__", "open_trajectory"]
