"""The dask client of a paper run: a local cluster, or a running scheduler (``--scheduler``).

A scheduler address is checked before a `distributed.Client` is made, because the client
alone can hang for ever or fail obscurely: on a port that accepts connections but never
answers it blocks in ``Client.start`` (``timeout=`` does not bound that), a server of
another protocol (HTTP) makes it read a text reply as a frame length (an allocation of
exabytes), and ``tls://`` without a TLS configuration raises a TypeError. Here each gives
a one-line `InputError` (exit status 2) within `DEADLINE` seconds in all:

- ``tcp://`` — connect (`CONNECT` s), then wait for the scheduler's greeting, which a dask
  scheduler sends at once: an 8-byte little-endian frame length, small (`ANSWER` s);
- ``tls://`` — connect; the TLS settings must be in the dask configuration
  (``distributed.comm.tls.*``);
- then the client itself, in a thread, given what is left of `DEADLINE`.
"""

from __future__ import annotations

import contextlib
import logging
import socket
import struct
import sys
import threading
import time
from urllib.parse import urlsplit

from polyshear.errors import InputError

DEADLINE = 15.0  # seconds, from the first probe to a connected client
LOCAL_WORKERS = 2  # worker processes of the local cluster, one thread each
CONNECT = 3.0
ANSWER = 5.0
_GREETING_LIMIT = 1 << 20  # a dask handshake is ~100 bytes


def parse(address: str) -> tuple[str, str, int]:
    """(scheme, host, port) of a scheduler address (``HOST:PORT`` means tcp)."""
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        raise InputError(f"bad dask scheduler address {address!r}") from None
    if parts.scheme not in ("tcp", "tls"):
        raise InputError(f"dask scheduler address {address!r}: the scheme must be tcp:// or tls://")
    if not host or not port:
        raise InputError(f"bad dask scheduler address {address!r} (expected tcp://HOST:PORT)")
    return parts.scheme, host, port


def probe(address: str) -> None:
    """Refuse (one line) an address where no dask scheduler answers; see the module docstring."""
    scheme, host, port = parse(address)
    try:
        sock = socket.create_connection((host, port), timeout=CONNECT)
    except OSError as exc:
        raise InputError(f"cannot reach dask scheduler {address!r} ({exc.strerror or type(exc).__name__})") from None
    with sock:
        if scheme == "tls":
            import dask

            if not (dask.config.get("distributed.comm.tls.client.cert", None)
                    or dask.config.get("distributed.comm.tls.ca-file", None)):
                raise InputError(f"dask scheduler {address!r}: tls:// needs a TLS configuration "
                                 f"(distributed.comm.tls.ca-file, .client.cert, .client.key)")
            return
        sock.settimeout(ANSWER)
        head = b""
        try:
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    raise InputError(f"{address!r} closed the connection: not a dask scheduler")
                head += chunk
        except socket.timeout:
            raise InputError(f"{address!r} accepted the connection but sent nothing in {ANSWER:g} s: "
                             f"not a dask scheduler, or a stalled one") from None
        except OSError as exc:
            raise InputError(f"{address!r}: {exc.strerror or type(exc).__name__}: not a dask scheduler") from None
    (length,) = struct.unpack("<Q", head)
    if not 0 < length < _GREETING_LIMIT:
        shown = head.decode("ascii", "replace").strip()
        raise InputError(f"{address!r} is not a dask scheduler (it sent {shown!r})")


def connect(address: str, deadline: float):
    """A `distributed.Client` on ``address``, made in a thread so that it cannot outlast ``deadline``
    (a `time.monotonic` value)."""
    from distributed import Client

    box: dict = {}

    def make():
        try:
            box["client"] = Client(address, timeout=max(1.0, deadline - time.monotonic()))
        except BaseException as exc:  # noqa: BLE001  (reported in the caller's thread)
            box["error"] = exc

    thread = threading.Thread(target=make, name="polyshear-scheduler-connect", daemon=True)
    thread.start()
    thread.join(max(0.0, deadline - time.monotonic()))
    if thread.is_alive():
        raise InputError(f"dask scheduler {address!r} did not complete the connection in {DEADLINE:g} s")
    if "error" in box:
        exc = box["error"]
        text = " ".join(str(exc).split())[:160]
        raise InputError(f"cannot connect to dask scheduler {address!r} ({type(exc).__name__}: {text})") from None
    return box["client"]


@contextlib.contextmanager
def open_client(scheduler: str | None):
    """A dask client: on ``scheduler`` (an address) if given, else a local 2-process cluster."""
    from distributed import Client, LocalCluster

    if scheduler:
        deadline = time.monotonic() + DEADLINE
        probe(scheduler)
        with connect(scheduler, deadline) as client:
            yield client
        return
    with LocalCluster(n_workers=LOCAL_WORKERS, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        keeper = WorkerKeeper(cluster, LOCAL_WORKERS)
        keeper.start()
        try:
            yield client
        finally:
            keeper.halt()


class WorkerKeeper(threading.Thread):
    """Keeps a local cluster at ``n`` workers: replaces a worker whose nanny gave up.

    A nanny restarts its worker process when the process dies, but if the new process
    dies too while it starts (killed right after it connected; measured: the nanny closes
    and the cluster stays one worker short for good), the nanny closes, and with every
    nanny closed a run waits for ever. Every ``every`` seconds a closed or failed nanny's
    slot is given to a new worker (`SpecCluster.scale`), with one line on stderr.
    """

    def __init__(self, cluster, n: int, every: float = 2.0, grace: float = 60.0):
        super().__init__(name="polyshear-worker-keeper", daemon=True)
        self.cluster, self.n, self.every, self.grace = cluster, int(n), float(every), float(grace)
        self.done, self.replaced = threading.Event(), 0

    def run(self):
        from distributed.core import Status

        gone = (Status.closed, Status.failed, Status.closing)
        missing_before: set = set()
        while not self.done.wait(self.every):
            workers = dict(self.cluster.workers)
            # a nanny that gave up is closed, then dropped from ``workers`` while its slot
            # stays in ``worker_spec``; a slot missing at two checks in a row is not starting
            missing = (set(self.cluster.worker_spec) - set(workers)) | {n for n, w in workers.items() if w.status in gone}
            lost, missing_before = missing & missing_before, missing
            if not lost or self.done.is_set():
                continue
            self.replaced += len(lost)
            print(f"polyshear.paper: {len(lost)} dask worker(s) could not be restarted after their process died; "
                  f"starting new ones", file=sys.stderr, flush=True)
            self.cluster.loop.add_callback(self._replace, sorted(lost, key=str))
            # a new worker takes seconds to start (~10 s on a loaded machine): leave it that long
            self.done.wait(self.grace)
            missing_before = set()

    def _replace(self, lost):
        if self.done.is_set():
            return
        for name in lost:
            self.cluster.worker_spec.pop(name, None)
            # a closed nanny left in ``workers`` makes the scale below wait out its close (docs/reliability.md)
            self.cluster.workers.pop(name, None)
        self.cluster.scale(self.n)  # new slots for the dropped ones; SpecCluster starts them

    def halt(self):
        self.done.set()
        self.join(timeout=self.every + 1.0)  # it wakes at once: every wait is on ``done``
