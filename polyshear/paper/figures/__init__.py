"""One module per figure of the paper (plus the tables); `ALL` lists their scenes in order.

Each module defines ``needs(settings)`` (its requirements), ``draw(results, settings)``
(drawing only: everything heavy is a cached step) and ``SCENE``.
"""

from polyshear.paper.figures import fig1a

ALL = [fig1a.SCENE]
