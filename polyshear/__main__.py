try:  # importing the package (numpy, xarray, numba) takes seconds: a Ctrl-C then is one line too
    from polyshear.cli import main
except KeyboardInterrupt:
    import sys

    print("python -m polyshear: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
