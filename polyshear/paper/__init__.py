"""``python -m polyshear.paper``: regenerate every figure and quoted number of the paper."""
