"""The package version, from the installed metadata (one home, importable without the rest)."""

from importlib.metadata import PackageNotFoundError, version


def installed(name: str, missing: str = "") -> str:
    """The installed version of distribution ``name``, or ``missing`` if it is not installed."""
    try:
        return version(name)
    except PackageNotFoundError:
        return missing


__version__ = installed("polyshear", "0.0.0+unknown")  # "unknown": a source tree that is not installed
