"""``--scheduler`` at addresses where no dask scheduler answers: one line, exit 2, bounded time."""

import functools
import http.server
import socket
import subprocess
import sys
import threading
import time

import pytest

from polyshear.paper import scheduler

LIMIT = scheduler.DEADLINE + 10  # the deadline plus the interpreter's start-up and imports (a quiet machine)


@functools.cache
def start_up_seconds() -> float:
    """What starting the command costs before it can try a scheduler, measured here once:
    on a loaded machine the imports alone can take longer than the fixed margin."""
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-c", "import polyshear.paper.__main__"], check=True, timeout=300)
    return time.monotonic() - t0


@pytest.fixture
def silent_server():
    """Accepts connections and never sends or reads a byte."""
    srv = socket.create_server(("127.0.0.1", 0))
    held, stop = [], threading.Event()

    def accept():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except (socket.timeout, OSError):
                continue

    t = threading.Thread(target=accept, daemon=True)
    t.start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    stop.set()
    t.join()
    for c in held:
        c.close()
    srv.close()


@pytest.fixture
def http_server():
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    yield srv.server_address[1]
    srv.shutdown()
    srv.server_close()


def run_paper(address, tmp_path):
    out = tmp_path / "out"
    allowance = start_up_seconds()
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "polyshear.paper", "--scheduler", address, "--figure", "fig1a",
                           "--out", str(out), "--no-progress"], capture_output=True, text=True, timeout=4 * LIMIT)
    # the bound is on the command's own waiting: its start-up, as measured just before, is taken off
    return proc, time.monotonic() - start - allowance, out


def run_inline(address, tmp_path, capsys):
    from polyshear.paper.__main__ import main

    out = tmp_path / "inline"
    start = time.monotonic()
    status = main(["--scheduler", address, "--figure", "fig1a", "--out", str(out), "--no-progress"])
    return subprocess.CompletedProcess([], status, "", capsys.readouterr().err), time.monotonic() - start, out


def check_refused(proc, seconds, out, words):
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(err) == 1 and words in err[0], err
    assert seconds < LIMIT, seconds
    assert not out.exists()


def test_a_port_that_accepts_but_never_answers(silent_server, tmp_path):
    proc, seconds, out = run_paper(silent_server, tmp_path)
    check_refused(proc, seconds, out, "sent nothing")


def test_an_http_server_is_not_a_scheduler(http_server, tmp_path, capsys):
    check_refused(*run_paper(f"tcp://127.0.0.1:{http_server}", tmp_path), "not a dask scheduler")
    check_refused(*run_inline(f"127.0.0.1:{http_server}", tmp_path, capsys), "not a dask scheduler")


def test_a_server_that_greets_in_another_protocol(tmp_path, capsys):
    srv = socket.create_server(("127.0.0.1", 0))

    def greet():
        conn, _ = srv.accept()
        conn.sendall(b"SSH-2.0-OpenSSH_9.6\r\n")
        time.sleep(2)
        conn.close()

    t = threading.Thread(target=greet, daemon=True)
    t.start()
    check_refused(*run_inline(f"tcp://127.0.0.1:{srv.getsockname()[1]}", tmp_path, capsys), "it sent 'SSH-2.0")
    srv.close()


def test_tls_without_a_tls_configuration(http_server, tmp_path, capsys):
    check_refused(*run_paper(f"tls://127.0.0.1:{http_server}", tmp_path), "TLS configuration")
    check_refused(*run_inline(f"tls://127.0.0.1:{http_server}", tmp_path, capsys), "TLS configuration")


def test_other_schemes_and_bad_addresses(tmp_path, capsys):
    for address, words in [("ws://127.0.0.1:1", "scheme"), ("tcp://127.0.0.1", "expected tcp://HOST:PORT"),
                           ("tcp://127.0.0.1:99999", "bad dask scheduler address"),
                           ("tcp://127.0.0.1:9", "cannot reach")]:
        check_refused(*run_inline(address, tmp_path, capsys), words)


def test_a_scheduler_greeting_that_stalls_after_the_probe_is_bounded(monkeypatch):
    # past the probe, the client is given what is left of the deadline, in a thread
    import distributed

    release = threading.Event()

    class Stuck:
        def __init__(self, *args, **kwargs):
            release.wait(30)

    monkeypatch.setattr(distributed, "Client", Stuck)
    start = time.monotonic()
    with pytest.raises(scheduler.InputError, match="did not complete the connection"):
        scheduler.connect("tcp://127.0.0.1:1", time.monotonic() + 1.0)
    release.set()
    assert time.monotonic() - start < 3


@pytest.mark.slow
def test_local_cluster_replaces_a_worker_whose_nanny_gave_up(capfd):
    """A nanny whose worker died again while restarting closes itself (seen when a
    replacement was killed right after it connected: the cluster then stayed one worker
    short for good). Here that state is made directly, by closing one nanny; without the
    keeper the cluster stays at one worker."""
    with scheduler.open_client(None) as client:
        client.wait_for_workers(scheduler.LOCAL_WORKERS, timeout=120)
        before = set(client.scheduler_info()["workers"])
        nanny = next(iter(client.cluster.workers.values()))
        client.cluster.sync(nanny.close, reason="its worker could not be restarted")
        assert nanny.status.name == "closed"
        # done once a new worker stands in the closed one's place (not when the count first
        # drops: the replacement may connect before the scheduler drops the old worker)
        deadline = time.monotonic() + 120
        now = before
        while not (len(now) == scheduler.LOCAL_WORKERS and now != before) and time.monotonic() < deadline:
            time.sleep(0.1)
            now = set(client.scheduler_info()["workers"])
        assert len(now) == scheduler.LOCAL_WORKERS and now != before, (before, now)
        assert client.submit(sum, [1, 2]).result(timeout=60) == 3
    assert "could not be restarted" in capfd.readouterr().err
