"""Every scene of ``python -m polyshear.paper``, in the order the paper shows them.

The one module that imports the figure modules (`polyshear.paper.figures`) and the tables
(`polyshear.paper.numbers`, `polyshear.paper.trade`); nothing they import imports it back.
"""

from __future__ import annotations

from polyshear.errors import InputError
from polyshear.paper import numbers, trade
from polyshear.paper.figures import d2min, fig1a, fig1b, fig2a, fig2b, fig3, fig4a, fig4b, fig5
from polyshear.paper.scenes import Scene

ALL: tuple[Scene, ...] = (fig1a.SCENE, fig1b.SCENE, fig2a.SCENE, fig2b.SCENE, fig3.SCENE, fig4a.SCENE, fig4b.SCENE,
                          fig5.SCENE, d2min.SCENE, numbers.SCENE, trade.SCENE)


def registry() -> dict[str, Scene]:
    """Every scene by name, in the paper's order."""
    return {s.name: s for s in ALL}


def select(names: list[str] | None) -> list[Scene]:
    """The scenes called ``names`` (all when None); unknown names are an `InputError`."""
    scenes = registry()
    if not names:
        return list(scenes.values())
    unknown = [n for n in names if n not in scenes]
    if unknown:
        raise InputError(f"unknown figure {unknown[0]!r} (choose from {', '.join(scenes)})")
    return [scenes[n] for n in dict.fromkeys(names)]
