"""Every path the paper pipeline reads or writes, in one place.

Layout under the output folder (default ``paper/out/`` in the source tree, or under the
current folder when the package is not run from a source tree)::

    <out>/fig1a.png, fig1a.pdf, ...    figures (one PNG + one PDF each)
    <out>/numbers.json, numbers.md      quoted numbers beside the paper's
    <out>/trade.json, trade.md          the speed-accuracy table
    <out>/cache/<kind>/<key>.<ext>      one cached step result (NetCDF or JSON)
    <out>/cache/<kind>/<key>.record.json  its record; written last, so it marks the entry done
    <out>/cache/.lock                   held (shared) by every run using the folder

With ``--scheduler`` the workers must see the same cache folder (a shared file system).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parents[2]


def default_out() -> Path:
    """``paper/out`` of the source tree if there is one, else ``./paper/out``."""
    root = _SOURCE_ROOT if (_SOURCE_ROOT / "pyproject.toml").is_file() else Path.cwd()
    return root / "paper" / "out"


@dataclass(frozen=True)
class Layout:
    """Paths of one output folder."""

    out: Path

    @property
    def cache(self) -> Path:
        return self.out / "cache"

    @property
    def lock(self) -> Path:
        return self.cache / ".lock"

    def figure(self, name: str, ext: str) -> Path:
        return self.out / f"{name}.{ext}"

    def step_data(self, kind: str, key: str, ext: str) -> Path:
        return self.cache / kind / f"{key}.{ext}"

    def step_record(self, kind: str, key: str) -> Path:
        return self.cache / kind / f"{key}.record.json"

    @property
    def numbers_json(self) -> Path:
        return self.out / "numbers.json"

    @property
    def numbers_md(self) -> Path:
        return self.out / "numbers.md"

    @property
    def trade_json(self) -> Path:
        return self.out / "trade.json"

    @property
    def trade_md(self) -> Path:
        return self.out / "trade.md"
