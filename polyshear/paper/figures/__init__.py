"""One module per figure of the paper (plus the tables); `ALL` lists their scenes in order.

Each module defines ``needs(settings)`` (its requirements), ``draw(results, settings)``
(drawing only: everything heavy is a cached step) and ``SCENE``.
"""

from polyshear.paper import numbers, trade
from polyshear.paper.figures import d2min, fig1a, fig1b, fig2a, fig2b, fig3, fig4a, fig4b

ALL = [fig1a.SCENE, fig1b.SCENE, fig2a.SCENE, fig2b.SCENE, fig3.SCENE, fig4a.SCENE, fig4b.SCENE, d2min.SCENE,
       numbers.SCENE, trade.SCENE]
