"""One module per figure of the paper; each defines ``needs(settings)`` (its requirements),
``draw(results, settings)`` (drawing only: everything heavy is a cached step) and ``SCENE``.

The ordered list of every scene, tables included, is `polyshear.paper.catalog`: this
package imports nothing, so a figure module can be imported alone.
"""
