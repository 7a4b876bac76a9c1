"""Which sizes dissipate: per-disk dissipation of a trajectory's frames, and binned by R.

The post-pass of `polyshear.dissipation` (why not stored per frame: docs/dissipation.md):
per-disk dissipation is each contact's b|Δv_ij|² split half-half, plus the disk's own drag.
"""

from __future__ import annotations

import numpy as np

from polyshear.dynamics import Integrator, State
from polyshear.errors import InputError
from polyshear.trajectory import spec_of


def frame_disk_dissipation(ds, frames=None, integrator=None):
    """Per-disk dissipation (frames, N) of a trajectory's frames, recomputed from positions.

    The velocity solve at each frame's positions is the integrator's own (cold start, so
    equal to the recorded totals to the solve's tolerance). ``frames``: indices (default all).
    """
    spec = spec_of(ds)
    radii = np.asarray(ds.radius.values, dtype=np.float64)
    if integrator is None:
        integrator = Integrator(spec, radii, float(ds.attrs["box_length"]))
    frames = np.arange(ds.sizes["frame"]) if frames is None else np.asarray(frames, dtype=np.int64)
    out = np.empty((len(frames), len(radii)))
    for k, f in enumerate(frames):
        state = State(np.ascontiguousarray(ds.position.values[f], dtype=np.float64),
                      np.ascontiguousarray(ds.image.values[f], dtype=np.int64), np.zeros((len(radii), 2)),
                      int(ds.step.values[f]))
        out[k] = integrator.disk_dissipation(state)
    return out


def disk_dissipation_by_radius(radius, disk_dissipation, bins=10):
    """Mean dissipation per disk versus R: (radius_mean, mean, error, count) per bin.

    ``radius`` (N,), ``disk_dissipation`` (frames, N) (`frame_disk_dissipation`); bins are
    log-spaced over the radii (or an int array of edges). The error is the standard error
    over frames of the bin's frame means (frames treated as independent: a within-run error).
    """
    radius = np.asarray(radius, dtype=float)
    per = np.asarray(disk_dissipation, dtype=float)
    if per.ndim != 2 or per.shape[1] != radius.shape[0]:
        raise InputError(f"disk_dissipation must have shape (frames, {radius.shape[0]}) (got {per.shape})")
    if per.shape[0] < 2:
        raise InputError("disk_dissipation needs at least 2 frames for an error")
    if np.isscalar(bins):
        if int(bins) < 1:
            raise InputError(f"bins must be >= 1 (got {bins})")
        edges = np.geomspace(radius.min(), radius.max() * (1 + 1e-12), int(bins) + 1)
    else:
        edges = np.asarray(bins, dtype=float)
    which = np.clip(np.searchsorted(edges, radius, side="right") - 1, 0, len(edges) - 2)
    count = np.bincount(which, minlength=len(edges) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        radius_mean = np.bincount(which, radius, minlength=len(count)) / count
        frame_means = np.stack([np.bincount(which, row, minlength=len(count)) for row in per]) / count
    mean = frame_means.mean(axis=0)
    error = frame_means.std(axis=0, ddof=1) / np.sqrt(per.shape[0])
    return radius_mean, mean, error, count
