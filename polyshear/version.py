"""The package version, from the installed metadata (one home, importable without the rest)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("polyshear")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
