"""Cost per frame of the value checks at open (polyshear.validate) at N = 2500.

Writes a synthetic trajectory (N disks, F frames, compressed and chunked like the
simulator's files), then times: reading every frame of position and image, the whole
`validate.check` on the file (dask-backed, read included), and the same on the data
already in memory (the arithmetic alone). Prints a table; docs/reliability.md quotes it.

    python benchmarks/validation_cost.py [N] [FRAMES]
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from polyshear import trajectory, validate
from polyshear.synthetic import synthetic_trajectory


def best(fn, repeat=5):
    """Least CPU time of this process over ``repeat`` calls (the machine is shared, so
    wall time is not the cost; dask's reads run in this process's threads)."""
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return min(times)


def main(n=2500, n_frames=200):
    ds = synthetic_trajectory(n=n, n_frames=n_frames, noise=0.01, seed=0)
    per = trajectory.frames_per_chunk(n, n_frames)
    enc = {v: dict(zlib=True, complevel=1, shuffle=True, chunksizes=(per, n, 2)) for v in ("position", "image")}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t.nc"
        ds.to_netcdf(path, encoding=enc)
        lazy = trajectory.open_trajectory(path, validate=False)
        read = best(lambda: (np.asarray(lazy.position.data), np.asarray(lazy.image.data)))
        on_file = best(lambda: validate.check(lazy, "bench"))
        header = best(lambda: validate.check_header(lazy, "bench"))
        lazy.close()
    mem = ds.load()
    in_memory = best(lambda: validate.check(mem, "bench"))
    print(f"N = {n}, {n_frames} frames, {per} frames per chunk")
    print("| what | CPU ms per frame |")
    print("|---|---|")
    for label, t in [("read position + image from the file", read), ("validate.check on the file (read included)", on_file),
                     ("validate.check_header only (validate=False)", header), ("validate.check in memory (arithmetic)", in_memory)]:
        print(f"| {label} | {1e3 * t / n_frames:.3f} |")


if __name__ == "__main__":
    main(*map(int, sys.argv[1:]))
