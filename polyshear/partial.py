"""The crash-safe partial run a simulation appends to and resumes from (`PartialRun`),
and from which the finished trajectory (`polyshear.writer`) is written.

Crash safety (a run may be killed with SIGKILL at any instant):

- A run in progress lives in the directory ``PATH.partial`` beside the target ``PATH``.
  Every file in it is written to a temporary name, flushed with fsync and moved into
  place with ``os.replace``, so each file is either absent or complete.
- ``packing.npz`` (radii, box side, initial positions) is written first, then
  ``spec.json`` (the parameters and polyshear version); a directory without
  ``spec.json`` holds nothing of value and is started afresh.
- Samples of the schedule are committed in groups of consecutive samples (one group
  per checkpoint interval of wall time, or one per sample), each group as one file
  ``samples-FIRST-LAST.npz``, and only then is ``checkpoint.npz`` (the dynamical state
  and the index of the next sample) replaced. A kill between the two leaves a group
  beyond the checkpoint; the resumed run deletes it (`PartialRun.discard_uncommitted`)
  and recomputes those samples bit for bit.
- A run hands each commit to one background thread (`PartialRun.commit` with
  ``wait=False``) and goes on stepping: at most one commit is in flight, in order, each
  exactly as above, so what is on disk at any instant is what some earlier instant of a
  synchronous run left. Its error is raised by the next commit, `finish` or `wait`.
- The finished NetCDF4 file is written inside the partial directory, fsynced and
  renamed onto ``PATH`` in one step; only then is the partial directory removed. A
  target ``PATH`` therefore only ever exists complete.

A group file holds, per key, the values of the samples that have it stacked along a
first axis (``KEY``) and those samples' indices (``KEY.samples``): a few large members,
written and read at the speed of the disk (one member per sample and key, the older
layout, is still read; its per-member overhead was most of the finished file's cost,
docs/performance.md, "The simulate command").
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import shutil
import zipfile
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from polyshear import interrupts, schema
from polyshear.atomic import atomic_write, fsync
from polyshear.errors import InputError, RunLocked
from polyshear.spec import SimulationSpec
from polyshear.version import __version__
from polyshear.writer import POWER_KEYS, TrajectoryWriter, frames_per_chunk, write_trajectory

PARTIAL_SUFFIX = ".partial"
SCALAR_KEYS = ("step", "potential_energy", "shear_stress")
_GROUP = re.compile(r"samples-(\d{6,})-(\d{6,})\.npz$")
_PARTIAL_ENTRY = re.compile(r"(spec\.json|packing\.npz|checkpoint\.npz|samples-\d{6,}-\d{6,}\.npz|final\.nc|\..*\.tmp(\.\w+)?)$")
_PER_SAMPLE = re.compile(r"(\d+)\.(.+)$")  # the member names of the older layout


def _save_npz(path: Path, arrays: dict) -> None:
    atomic_write(path, lambda f: np.savez(f, **arrays))


def _load_npz(path: Path, keys=None) -> dict:
    try:
        with np.load(path, allow_pickle=False) as data:  # an npz member is read only when asked for
            return {k: data[k] for k in (data.files if keys is None else keys)}
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as exc:  # only a disk fault or a foreign hand gets here
        raise InputError(f"{path} is damaged ({type(exc).__name__}); remove {path.parent} to start the run again") from None


def _damaged(path: Path, exc: Exception) -> InputError:
    return InputError(f"{path} is damaged ({type(exc).__name__}); remove {path.parent} to start the run again")


def _group_columns(path: Path, keys) -> dict:
    """``key -> (sample indices (k,), values stacked (k, ...))`` of a group file, for the
    ``keys`` it holds (either layout)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            names = data.files
            if any(_PER_SAMPLE.match(name) for name in names):  # one member per sample and key
                found = {}
                for name in names:
                    index, key = _PER_SAMPLE.match(name).groups()
                    if key in keys:
                        found.setdefault(key, []).append((int(index), data[name]))
                return {key: (np.array([i for i, _ in rows], dtype=np.int64), np.stack([v for _, v in rows]))
                        for key, rows in ((k, sorted(r, key=lambda x: x[0])) for k, r in found.items())}
            return {key: (data[f"{key}.samples"], data[key]) for key in keys if key in names}
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise _damaged(path, exc) from None


class PartialRun:
    """The directory ``PATH.partial`` holding a run in progress (see the module docstring).

    Samples are numbered 0, 1, ... in schedule order; each is a dict of arrays. They are
    committed in groups of consecutive samples, one file per group. The checkpoint is a
    dict of arrays plus ``next_sample``, the number of samples committed.
    """

    FRAME_KEYS = ("step", "position", "image", "potential_energy", "shear_stress")

    def __init__(self, target) -> None:
        self.target = Path(target)
        self.dir = self.target.with_name(self.target.name + PARTIAL_SUFFIX)
        self._lock_fd: int | None = None
        self._writer = None  # the finished file written as samples are committed (`start_writer`)
        self._scalars: dict[int, dict] = {}  # the log's scalars of the samples committed by this process
        self._committer: ThreadPoolExecutor | None = None  # the background thread of ``commit(wait=False)``
        self._in_flight: Future | None = None

    # inspection
    def exists(self) -> bool:
        return self.dir.exists()

    def is_ours(self) -> bool:
        """A directory whose entries are all of the kinds this class writes."""
        return self.dir.is_dir() and all(_PARTIAL_ENTRY.match(p.name) for p in self.dir.iterdir())

    def has_spec(self) -> bool:
        return (self.dir / "spec.json").is_file()

    def recorded(self) -> tuple[SimulationSpec, str]:
        """The parameters and polyshear version the partial run was started with."""
        path = self.dir / "spec.json"
        try:
            meta = json.loads(path.read_text())
            return SimulationSpec.from_attrs(meta["spec"]), meta["polyshear_version"]
        except (OSError, ValueError, KeyError, TypeError) as exc:  # InputError is a ValueError too
            raise InputError(f"{path} is damaged ({exc}); remove {self.dir} to start the run again") from None

    def packing(self) -> tuple[np.ndarray, np.ndarray, float]:
        """``(radii, positions, box_length)`` of the initial packing."""
        data = _load_npz(self.dir / "packing.npz")
        return data["radii"], data["positions"], float(data["box_length"])

    def checkpoint(self) -> dict | None:
        path = self.dir / "checkpoint.npz"
        return _load_npz(path) if path.is_file() else None

    def groups(self) -> list[tuple[int, int, Path]]:
        """``(first, last, path)`` of every stored group of samples, in order."""
        found = ((_GROUP.match(p.name), p) for p in self.dir.iterdir())
        return sorted((int(m[1]), int(m[2]), p) for m, p in found if m)

    def columns(self, indices, keys, groups=None, load=None) -> dict:
        """``key -> values of samples ``indices`` stacked`` (each group file opened once;
        ``load(path, keys)`` reads one, `_group_columns` unless given)."""
        indices = np.asarray(indices, dtype=np.int64)
        out, filled = {}, {key: np.zeros(len(indices), dtype=bool) for key in keys}
        for first, last, path in (self.groups() if groups is None else groups):
            inside = (indices >= first) & (indices <= last)
            if not inside.any():
                continue
            for key, (have, values) in (load or _group_columns)(path, keys).items():
                slot = np.searchsorted(have, indices[inside])
                ok = (slot < len(have)) & (have[np.minimum(slot, len(have) - 1)] == indices[inside])
                if key not in out:
                    out[key] = np.zeros((len(indices),) + values.shape[1:], dtype=values.dtype)
                where = np.flatnonzero(inside)[ok]
                out[key][where] = values[slot[ok]]
                filled[key][where] = True
        for key in keys:
            if not filled[key].all():
                missing = int(indices[~filled[key]][0])
                raise InputError(f"{self.dir} lacks sample {missing}; remove it to start the run again")
        return out

    def samples(self, indices, keys=None) -> list[dict]:
        """Samples ``indices`` (only ``keys`` of each, if given) as dicts, opening each group file once."""
        slots = {int(i): k for k, i in enumerate(indices)}
        found = [None] * len(slots)
        for first, last, path in self.groups():
            if not any(first <= i <= last for i in slots):
                continue
            wanted = _group_keys(path) if keys is None else keys
            for key, (have, values) in _group_columns(path, wanted).items():
                for i, value in zip(have.tolist(), values):
                    if i in slots:
                        found[slots[i]] = found[slots[i]] or {}
                        found[slots[i]][key] = value
        missing = [i for i, k in slots.items() if found[k] is None]
        if missing:
            raise InputError(f"{self.dir} lacks sample {missing[0]}; remove it to start the run again")
        return found

    # writing
    def lock(self) -> None:
        """Hold an exclusive lock on the directory (released when the process ends, even by SIGKILL)."""
        self.dir.mkdir(exist_ok=True)
        fd = os.open(self.dir, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise RunLocked(f"another process is writing {self.target} (lock on {self.dir})") from None
        self._lock_fd = fd

    def unlock(self) -> None:
        # the commit in flight finishes before the lock goes. Its error, if any, was the
        # caller's to see, or the caller is already failing for another reason. A Ctrl-C
        # here (a disk that hangs) leaves at once with the lock held until the process ends.
        with contextlib.suppress(Exception):
            self.wait()
        if self._committer is not None:
            self._committer.shutdown()
            self._committer = None
        self._drop_writer()
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def start(self, spec: SimulationSpec, radii, positions, box_length: float) -> None:
        """Empty the directory and record the packing, then the parameters (in that order)."""
        (self.dir / "spec.json").unlink(missing_ok=True)  # first: a kill while emptying leaves a fresh start
        for p in self.dir.iterdir():
            p.unlink()
        _save_npz(self.dir / "packing.npz", dict(radii=np.asarray(radii, dtype=np.float64),
                                                 positions=np.asarray(positions, dtype=np.float64),
                                                 box_length=np.float64(box_length)))
        meta = dict(spec=spec.to_attrs(), polyshear_version=__version__, schema=schema.schema_tag("trajectory"))
        atomic_write(self.dir / "spec.json", lambda f: f.write(json.dumps(meta, indent=1).encode()))

    def start_writer(self, spec: SimulationSpec, n_frames: int) -> None:
        """Write the finished file (``final.nc`` here) as frames are committed, from the
        first sample on: `finish` then only closes it, instead of reading every frame back
        (docs/performance.md, "The simulate command"). Only a run from sample 0 does this; a
        resumed one writes the file at `finish`, and so does a run whose writer failed
        (a full disk: the committed groups stay the record)."""
        radii, _, box_length = self.packing()
        try:
            self._writer = TrajectoryWriter(self.dir / "final.nc", spec, box_length, radii, n_frames)
        except (OSError, RuntimeError):
            self._drop_writer()

    def _drop_writer(self) -> None:
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.abort()
            except (OSError, RuntimeError):
                pass
            (self.dir / "final.nc").unlink(missing_ok=True)

    def _feed(self, arrays: dict) -> None:
        """The frames of a group (its stacked arrays, as stored) to the writer."""
        if self._writer is None or "position" not in arrays:
            return
        try:
            rows = np.searchsorted(arrays["step.samples"], arrays["position.samples"])
            self._writer.add({k: v if k in ("position", "image") else v[rows]
                              for k, v in arrays.items() if not k.endswith(".samples")})
        except (OSError, RuntimeError, KeyError):
            self._drop_writer()

    def commit(self, samples: dict[int, dict], checkpoint: dict, wait: bool = True) -> None:
        """Store consecutive samples (index → arrays) as one group, then the checkpoint that follows them.

        ``wait=False``: copy the checkpoint's arrays, hand the writing to the background
        thread and return (the samples' arrays must not be changed afterwards). Either way
        the commit handed off before is waited for first, and its error raised here.
        """
        self.wait()
        if wait:
            self._commit_now(samples, checkpoint)
            return
        checkpoint = {key: np.array(value, copy=True) for key, value in checkpoint.items()}
        if self._committer is None:
            self._committer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="polyshear-commit")
        self._in_flight = self._committer.submit(self._commit_now, dict(samples), checkpoint)

    def wait(self) -> None:
        """Block until the commit handed to the background thread is on disk; raise its error."""
        future = self._in_flight
        if future is not None:
            try:
                future.result()
            finally:  # kept if the wait itself was interrupted
                if future.done():
                    self._in_flight = None

    def _commit_now(self, samples: dict[int, dict], checkpoint: dict) -> None:
        first, last = min(samples), max(samples)
        if sorted(samples) != list(range(first, last + 1)):
            raise InputError(f"samples committed together must be consecutive (got {sorted(samples)})")
        rows = {}
        for i in sorted(samples):
            for key, value in samples[i].items():
                rows.setdefault(key, []).append((i, value))
        arrays = {}
        for key, pairs in rows.items():
            arrays[key] = np.stack([np.asarray(v) for _, v in pairs])
            arrays[f"{key}.samples"] = np.array([i for i, _ in pairs], dtype=np.int64)
        _save_npz(self.dir / f"samples-{first:06d}-{last:06d}.npz", arrays)
        _save_npz(self.dir / "checkpoint.npz", {**checkpoint, "next_sample": np.int64(last + 1)})
        self._feed(arrays)
        for i, sample in samples.items():
            self._scalars[i] = {k: v for k, v in sample.items() if np.ndim(v) == 0}

    def discard_uncommitted(self, next_sample: int) -> None:
        """Delete groups written after the checkpoint (a kill between group and checkpoint)."""
        for first, _, path in self.groups():
            if first >= next_sample:
                path.unlink()

    def finish(self, spec: SimulationSpec, frame_samples: list[int], log_samples: list[int]) -> Path:
        """Write the finished trajectory from the committed samples, rename it onto the target, clean up.

        ``frame_samples`` are the sample indices that are frames (holding ``position`` and
        ``image``); ``log_samples`` those that enter the energy/stress log.
        """
        self.wait()
        groups = self.groups()
        final = self.dir / "final.nc"
        writer = self._writer
        if writer is not None and writer.written + sum(b[0] for b in writer._pending) == len(frame_samples) and all(
                i in self._scalars for i in log_samples):
            log = {k: np.array([self._scalars[i][k] for i in log_samples]) for k in SCALAR_KEYS + POWER_KEYS}
            self._writer = None
            try:
                writer.close(log)
            finally:
                writer.abort()
        else:
            self._drop_writer()
            radii, _, box_length = self.packing()
            power = all(POWER_KEYS[0] in _group_keys(path) for _, _, path in groups)
            scalars = SCALAR_KEYS + (POWER_KEYS if power else ())
            log = self.columns(log_samples, scalars, groups)
            blocks = self._frame_blocks(frame_samples, frames_per_chunk(radii.shape[0], len(frame_samples)), scalars,
                                        groups)
            write_trajectory(final, spec, box_length, radii, blocks, len(frame_samples), log=log)
        with open(final, "rb+") as f:
            os.fsync(f.fileno())
        with interrupts.held():  # from the rename on the run is complete: a Ctrl-C must not say otherwise
            os.replace(final, self.target)
            fsync(self.target.parent)
            self.remove()
        return self.target

    def _frame_blocks(self, indices: list[int], size: int, scalars, groups):
        """Blocks of ``size`` consecutive frames (the finished file's chunks), reading each
        group file once (the last one read is kept: a group may span two blocks)."""
        keys = ("position", "image") + tuple(scalars)
        last = {}

        def load(path, wanted):
            if path not in last:
                last.clear()
                last[path] = _group_columns(path, keys)
            return last[path]

        for start in range(0, len(indices), size):
            block = indices[start:start + size]
            inside = [g for g in groups if g[1] >= block[0] and g[0] <= block[-1]]
            yield self.columns(block, keys, inside, load)

    def remove(self) -> None:
        self.unlock()
        shutil.rmtree(self.dir, ignore_errors=True)


def _group_keys(path: Path) -> set:
    """The keys a group file holds (either layout), from its member names alone."""
    try:
        with zipfile.ZipFile(path) as z:
            names = [n.removesuffix(".npy") for n in z.namelist()]
    except (OSError, zipfile.BadZipFile) as exc:
        raise _damaged(path, exc) from None
    return {m[2] if (m := _PER_SAMPLE.match(n)) else n for n in names if not n.endswith(".samples")}
