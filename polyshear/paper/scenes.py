"""What a figure is: its requirements (`Need`) and its drawing (`Scene`).

The list of every scene is `polyshear.paper.catalog` (which imports the figure modules;
they import this module, never the catalog). A `Scene` is one output of ``python -m polyshear.paper``: a figure (PNG + PDF), or a
table (``numbers``). It declares its requirements as `Need` items (a system, an
analysis step and its options); `steps.request` turns each into a cached analysis
`Step` on top of the system's simulation `Step`, so two figures that need the same
analysis of the same run share one cache entry. ``--figure NAME`` builds only the steps
of the named scenes. The trade study builds its own, larger set of steps
(`polyshear.paper.trade.needs`).

``draw(data, settings)`` receives the opened results (a dict name → xarray Dataset or
JSON dict) and returns a matplotlib figure, or writes tables; it never computes anything
heavy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable



@dataclass(frozen=True)
class Need:
    """One requirement: analysis ``analysis`` of system ``system`` with ``options``."""

    name: str
    analysis: str
    system: str
    options: tuple = ()  # (key, value) pairs, hashable

    def describe(self) -> str:
        opts = ", ".join(f"{k}={v}" for k, v in self.options)
        return f"{self.analysis}({self.system}{', ' + opts if opts else ''})"


@dataclass(frozen=True)
class Scene:
    name: str
    title: str
    draw: Callable
    needs: Callable  # settings -> tuple[Need, ...] or dict[name, Step]
    kind: str = "figure"  # "figure" (PNG + PDF) or "table" (draw writes its own files)
    reports_unstable: bool = False  # draw() reports unstable runs itself (else they stop the scene)
