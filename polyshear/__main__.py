"""``python -m polyshear``: the `polyshear.cli` command line.

Started in the folder that holds a clone named ``polyshear/``, Python finds that folder
first, as a namespace package (it has no ``__init__.py``); an editable install still
resolves ``polyshear.__main__`` (this file), but ``polyshear`` itself is the empty
namespace. Then the folder is taken off ``sys.path`` and the installed package imported
instead, with a one-line note (README, "Troubleshooting"); ``import polyshear`` typed in
Python there cannot be helped the same way: start Python elsewhere.
"""

import sys
from pathlib import Path


def _unshadow() -> None:
    package = sys.modules.get("polyshear")
    if package is None or getattr(package, "__file__", None) is not None:
        return  # the real package
    shadows = [Path(p).resolve() for p in getattr(package, "__path__", [])]
    parents = {p.parent for p in shadows}
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() not in parents]
    for name in [m for m in sys.modules if m == "polyshear" or m.startswith("polyshear.")]:
        if name != "polyshear.__main__":
            del sys.modules[name]
    import polyshear

    if getattr(polyshear, "__file__", None) is None:
        print(f"python -m polyshear: error: {', '.join(map(str, shadows))} is not the polyshear package "
              "(a clone's folder?) and no installed polyshear was found; run from another folder or "
              "`pip install -e` the clone", file=sys.stderr)
        raise SystemExit(2)
    print(f"python -m polyshear: note: ignoring the folder {shadows[0]} (not a package); "
          f"using {Path(polyshear.__file__).parent}", file=sys.stderr)


try:  # importing the package (numpy, xarray, numba) takes seconds: a Ctrl-C then is one line too
    _unshadow()
    from polyshear import interrupts
    from polyshear.cli import main
except KeyboardInterrupt:
    import os

    print("python -m polyshear: interrupted", file=sys.stderr)
    sys.stderr.flush()
    os._exit(130)  # as interrupts.exit_interrupted, which may not be importable yet

interrupts.install()
status = main()
interrupts.ignored_from_now()  # the work is done: no death by SIGINT during the interpreter's teardown
if status == 130:
    interrupts.exit_interrupted()
raise SystemExit(status)
