import sys

print("python -m polyshear.paper: not available yet (the figure pipeline has not landed)", file=sys.stderr)
raise SystemExit(1)
