"""Run a graph of cached steps on dask.distributed (or inline), computing only what is missing.

A `Step` is (kind, parameters, input steps). Its key (see `cache.step_key`) names its
cache entry: ``<out>/cache/<kind>/<key>.<ext>`` plus ``<key>.record.json``. `run` walks
the graph from the requested steps, skips every step whose record exists (a cache hit),
and submits the rest to a dask client with their inputs as dependencies, so independent
simulations and analyses run side by side on the workers. Each step function runs on a
worker with dask's synchronous scheduler (one thread per worker; the parallelism is
across steps), writes its data file atomically, and the record is written after it.

Step functions are registered with `register(kind, ext)` and called as
``fn(params: dict, inputs: list[Path], out: Path) -> dict | None``; the returned dict is
stored in the record (the wall time is added). The functions must be importable on the
workers. This runner knows no kind by name: the module defining the step functions
(`polyshear.paper.steps` for the paper) registers them when it is imported, and the
caller passes its warm-up function to `run`, so the runner never imports its steps.

A cache entry that is there but cannot be read (`cache.unreadable`: a truncated data file
or record) is deleted, announced in one line on stderr, and computed again.
"""

from __future__ import annotations

import datetime
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from polyshear.version import __version__
from polyshear.paper import cache
from polyshear.paper.paths import Layout


@dataclass(frozen=True)
class Kind:
    name: str
    ext: str
    fn: Callable


KINDS: dict[str, Kind] = {}


def register(name: str, ext: str):
    """Decorator: make ``fn`` the step function of ``name``, writing ``<key>.<ext>``."""

    def decorate(fn):
        KINDS[name] = Kind(name, ext, fn)
        return fn

    return decorate


def kind(name: str) -> Kind:
    """The registered step kind ``name`` (its module must have been imported)."""
    try:
        return KINDS[name]
    except KeyError:
        raise KeyError(f"no step kind {name!r} is registered (import the module that defines it, "
                       f"e.g. polyshear.paper.steps)") from None


@dataclass(frozen=True)
class Step:
    """One cached computation: ``kind`` applied to ``params`` and the outputs of ``inputs``."""

    kind: str
    params_json: str
    inputs: tuple["Step", ...] = ()
    label: str = field(default="", compare=False)

    @classmethod
    def make(cls, kind: str, params: dict, inputs=(), label: str = "") -> "Step":
        return cls(kind, cache.canonical_json(params), tuple(inputs), label)

    @property
    def params(self) -> dict:
        return json.loads(self.params_json)

    @property
    def key(self) -> str:
        return cache.step_key(self.kind, self.params, tuple(s.key for s in self.inputs),
                              code=cache.code_fingerprint(kind(self.kind).fn))

    def data(self, layout: Layout) -> Path:
        return layout.step_data(self.kind, self.key, kind(self.kind).ext)

    def record(self, layout: Layout) -> Path:
        return layout.step_record(self.kind, self.key)

    def done(self, layout: Layout) -> bool:
        return self.record(layout).is_file() and self.data(layout).is_file()

    def describe(self) -> str:
        return f"{self.kind} {self.label}".strip()


def closure(targets) -> list[Step]:
    """Every step the targets need, inputs before the steps that read them, no repeats."""
    order: list[Step] = []
    seen: set[str] = set()

    def visit(step: Step):
        if step.key in seen:
            return
        for s in step.inputs:
            visit(s)
        seen.add(step.key)
        order.append(step)

    for t in targets:
        visit(t)
    return order


def execute(fn: Callable, kind_name: str, params: dict, inputs: list[str], data: str, record: str,
            input_keys: list[str], *_deps) -> dict:
    """Run one step (on a worker): data file first, then its record. Returns the record.

    ``_deps`` are the results of the input steps, passed only so that dask runs them first.
    """
    import dask

    Path(data).parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with dask.config.set(scheduler="synchronous"):
        extra = fn(params, [Path(p) for p in inputs], Path(data)) or {}
    rec = dict(
        kind=kind_name, params=params, inputs=input_keys, polyshear_version=__version__,
        wall_seconds=time.perf_counter() - start,
        finished=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    )
    rec.update(extra)
    cache.write_json(Path(record), rec)
    return rec


@dataclass
class Report:
    """What a run did: keys found in the cache and keys computed, by kind."""

    hits: list[Step] = field(default_factory=list)
    computed: list[Step] = field(default_factory=list)
    records: dict[str, dict] = field(default_factory=dict)

    def count(self, which: str, kind_name: str | None = None) -> int:
        steps = self.hits if which == "hits" else self.computed
        return sum(1 for s in steps if kind_name is None or s.kind == kind_name)


class StepFailed(RuntimeError):
    pass


def _args(step: Step, layout: Layout) -> tuple:
    return (
        kind(step.kind).fn, step.kind, step.params, [str(s.data(layout)) for s in step.inputs], str(step.data(layout)),
        str(step.record(layout)), [s.key for s in step.inputs],
    )


def run(targets, layout: Layout, client=None, progress: bool = True, warm_up: Callable | None = None) -> Report:
    """Compute every missing step that ``targets`` need; ``client=None`` runs inline.

    ``warm_up(models)``, if given, runs on every worker before the first simulation or
    accumulation (``models``: the (dissipation, contact_law) pairs to be simulated).
    """
    report = Report()
    pending = []
    for step in closure(targets):
        if step.done(layout) and not _damaged(step, layout):
            report.hits.append(step)
            report.records[step.key] = cache.read_json(step.record(layout))
        else:
            pending.append(step)
    if not pending:
        return report
    models = sorted({(s.params["dissipation"], s.params["contact_law"]) for s in pending if s.kind == "simulate"})
    if warm_up is not None and (models or any(s.kind == "accumulate" for s in pending)):
        _warm_up(warm_up, client, models, progress)
    bar = _bar(len(pending), progress)
    clock = _RunClock(pending)
    try:
        if client is None:
            for step in pending:
                report.records[step.key] = execute(*_args(step, layout))
                report.computed.append(step)
                bar.set_postfix_str(clock(step))
                bar.update()
        else:
            _run_distributed(pending, layout, client, report, bar, clock)
    finally:
        bar.close()
    return report


def _damaged(step: Step, layout: Layout) -> bool:
    """True (after deleting the entry and saying so) when a finished entry cannot be read."""
    data, record = step.data(layout), step.record(layout)
    why = cache.unreadable(data, record)
    if not why:
        return False
    print(f"polyshear.paper: damaged cache entry {data.relative_to(layout.out)} ({why}): computing it again",
          file=sys.stderr)
    record.unlink(missing_ok=True)  # the record first: without it the entry reads as unfinished
    data.unlink(missing_ok=True)
    return True


def _warm_up(warm_up: Callable, client, models, progress: bool) -> None:
    """Compile the kernels on every worker first (keeps compilation out of recorded wall times)."""
    if progress:
        print("polyshear.paper: compiling / loading the Numba kernels on the workers", file=sys.stderr)
    if client is None:
        warm_up(models)
    else:
        # a worker lost meanwhile is replaced by one that compiles on its first step: not an error
        client.run(warm_up, models, on_error="return")


def _run_distributed(pending: list[Step], layout: Layout, client, report: Report, bar, clock) -> None:
    from distributed import as_completed

    futures = {}
    by_future = {}
    for step in submission_order(pending):
        deps = [futures[s.key] for s in step.inputs if s.key in futures]
        fut = client.submit(execute, *_args(step, layout), *deps, key=f"{step.kind}-{step.key}", pure=False,
                            priority=1 if step.kind == "simulate" else 0)
        futures[step.key] = fut
        by_future[fut.key] = step
    failures = []
    for fut in as_completed(list(futures.values())):
        step = by_future[fut.key]
        if fut.status == "error":
            exc = fut.exception()
            failures.append((step, exc))
            continue
        report.records[step.key] = fut.result()
        report.computed.append(step)
        bar.set_postfix_str(clock(step))
        bar.update()
    if failures:
        step, exc = failures[0]
        from polyshear.errors import InputError

        if isinstance(exc, InputError):
            raise exc
        raise StepFailed(f"{len(failures)} step(s) failed; first: {step.describe()}: {type(exc).__name__}: {exc}") from exc


def submission_order(pending: list[Step]) -> list[Step]:
    """Simulations first, the longest first, then the rest in their (inputs-first) order.

    Dask hands the first tasks submitted to idle workers at once and keeps later ones
    queued, so the order of submission, more than the priority, decides what starts
    first: a long run started last leaves one worker busy while the other idles (the
    paper preset's bidisperse run, started fifth, cost ~3 min of an idle worker).
    """
    sims = sorted((s for s in pending if s.kind == "simulate"), key=_expected_cost, reverse=True)
    return sims + [s for s in pending if s.kind != "simulate"]


def _expected_cost(step: Step) -> float:
    """Relative cost of a simulation: particle-steps, the contact model ~10x mean-field."""
    p = step.params
    steps = p.get("strain", 0.0) / (p.get("strain_rate", 1.0) * p.get("dt", 1.0))
    return p.get("n", 0) * steps * (10.0 if p.get("dissipation") == "contact" else 1.0)


class _RunClock:
    """"runs done/total, ETA" for the bar: simulations are most of the cost, so the time
    left is the time per finished run times the runs left (none before the first ends)."""

    def __init__(self, pending):
        self.total = sum(s.kind in ("simulate", "synthetic") for s in pending)
        self.done, self.t0 = 0, time.monotonic()

    def __call__(self, step: Step) -> str:
        if step.kind in ("simulate", "synthetic"):
            self.done += 1
        if not self.total:
            return step.describe()
        eta = ""
        if 0 < self.done < self.total:
            left = (time.monotonic() - self.t0) / self.done * (self.total - self.done)
            eta = f", ETA {int(left // 60)} min {int(left % 60):02d} s"
        return f"runs {self.done}/{self.total}{eta} | {step.describe()}"


def _bar(total: int, progress: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="steps", unit="step", disable=not progress, dynamic_ncols=True)
