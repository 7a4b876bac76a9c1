"""Plan, compute and draw: the Python entry point behind ``python -m polyshear.paper``.

``make(settings, scenes, layout, client)`` turns the scenes' requirements into steps,
runs the missing ones (`pipeline.run`), then draws every scene from the cached results
and writes it atomically. Returns a `Summary` (cache hits, computed steps, outputs).

A run holds a shared lock on the output folder (`in_folder`). Temporary files that a
killed run (or a killed worker) left behind (`polyshear.atomic.TEMPORARY` names, only
under the output folder) are deleted at the start and at the end of a run, when no other
run holds the lock: never a live writer's file.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import xarray as xr

from polyshear import atomic
from polyshear.version import __version__
from polyshear.errors import InputError
from polyshear.paper import cache, pipeline, steps, style
from polyshear.paper.paths import Layout
from polyshear.paper.presets import Settings
from polyshear.paper.scenes import Scene


@dataclass(frozen=True)
class Result:
    """One cached step as a figure sees it: its data and its record (parameters, wall time)."""

    data: object  # xarray Dataset (NetCDF steps) or dict (JSON steps)
    record: dict
    step: pipeline.Step
    records: dict  # key → record of every step this one depends on (itself included)


@dataclass
class Summary:
    report: pipeline.Report
    outputs: list[Path] = field(default_factory=list)
    seconds: float = 0.0


def plan(scenes: list[Scene], settings: Settings) -> dict[str, dict[str, pipeline.Step]]:
    """For each scene, its named steps."""
    return {scene.name: steps.steps_for(scene, settings) for scene in scenes}


def open_result(step: pipeline.Step, layout: Layout, records: dict) -> Result:
    path = step.data(layout)
    if path.suffix == ".nc":
        with xr.open_dataset(path) as ds:
            data = ds.load()
    else:
        data = cache.read_json(path)
    upstream = {s.key: records[s.key] for s in pipeline.closure([step])}
    return Result(data, records[step.key], step, upstream)


@contextlib.contextmanager
def in_folder(layout: Layout):
    """Hold a shared lock on ``layout``'s folder for the block; remove stale temporary files
    before and after it when this is the only run there."""
    layout.lock.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(layout.lock, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        _clean_if_alone(fd, layout)
        fcntl.flock(fd, fcntl.LOCK_SH)
        yield
        _clean_if_alone(fd, layout)
    finally:
        os.close(fd)  # releases the lock


def _clean_if_alone(fd: int, layout: Layout) -> None:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:  # another run uses the folder: its temporary files may be live
        return
    try:
        removed = atomic.remove_stale(layout.out)
    finally:
        fcntl.flock(fd, fcntl.LOCK_SH)
    if removed:
        print(f"polyshear.paper: removed {len(removed)} temporary file(s) left by an interrupted run "
              f"(e.g. {removed[0].relative_to(layout.out)})", file=sys.stderr)


def make(settings: Settings, scenes: list[Scene], layout: Layout, client=None, progress: bool = True) -> Summary:
    with in_folder(layout):
        return _make(settings, scenes, layout, client, progress)


def _make(settings: Settings, scenes: list[Scene], layout: Layout, client, progress: bool) -> Summary:
    start = time.perf_counter()
    plans = plan(scenes, settings)
    targets = [s for named in plans.values() for s in named.values()]
    report = pipeline.run(targets, layout, client=client, progress=progress, warm_up=steps.warm_up)
    summary = Summary(report)
    opened = {}  # key → Result: scenes share most of their steps, and drawing only reads them
    for scene in scenes:
        results = {}
        for name, step in plans[scene.name].items():
            if step.key not in opened:
                opened[step.key] = open_result(step, layout, report.records)
            results[name] = opened[step.key]
        if not scene.reports_unstable:
            for r in results.values():
                if getattr(r.data, "attrs", {}).get("unstable"):
                    raise InputError(f"{scene.name} needs {r.step.describe()}, which {r.data.attrs['unstable']}")
        # the cache keeps entries across releases (polyshear.paper.cache): say which made them
        made_by = sorted({rec.get("polyshear_version", "unknown")
                          for r in results.values() for rec in r.records.values()})
        provenance = dict(figure=scene.name, preset=settings.preset, polyshear_version=__version__,
                          steps_made_by=made_by, settings=settings.to_dict(),
                          steps={n: r.step.key for n, r in results.items()})
        if scene.kind == "figure":
            with style.paper_style():
                fig = scene.draw(results, settings)
                png, pdf = layout.figure(scene.name, "png"), layout.figure(scene.name, "pdf")
                style.save(fig, png, pdf, provenance)
            summary.outputs += [png, pdf]
        else:
            summary.outputs += scene.draw(results, settings, layout, provenance)
    summary.seconds = time.perf_counter() - start
    return summary
