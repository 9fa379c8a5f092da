"""Dask with timeouts: a malformed address, a closed port, a listener that is not Dask,
a worker's address, a scheduler without workers and workers leaving mid-campaign each give one
clear error within their timeout; a campaign on a real scheduler ends without a traceback.

Only loopback addresses are used. The schedulers and workers are processes of their own (their
threads must not live in this test process, whose fork pool other tests use).
"""

import os
import socket
import subprocess
import sys
import threading
import time

import pytest

from sim.cli import build_parser
from sim.cli import main as cli_main
from sim.cli.options import dask_timeouts
from sim.study.engine.executors import DaskTimeouts, _worker_watch, make_workers

pytest.importorskip("distributed", reason="dask.distributed is not installed")

GUARD = 30.0    # s: generous hang guard for one connection attempt (the timeouts are 1-3 s)
FAST = DaskTimeouts(connect=1.0, workers=2.0)
CLI = ["compare", "--task", "B", "--controllers", "mbpid", "--t-final", "20", "--seeds", "1",
       "--calm", "--sensor", "ideal", "--no-figures", "--quiet"]
ENV = dict(os.environ, PYTHONWARNINGS="ignore")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(port: int, proc: subprocess.Popen, what: str) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"the {what} exited: {proc.stderr.read()}"
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"the {what} did not listen on {port} within 60 s")


def _start(args, port, what):
    proc = subprocess.Popen([sys.executable, "-m", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=ENV)
    _wait_listening(port, proc, what)
    return proc


def _stop(*procs):
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


@pytest.fixture(scope="module")
def scheduler():
    """A Dask scheduler on 127.0.0.1 (its own process) and nothing else: ``tcp://...``."""
    port = _free_port()
    proc = _start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                   "--no-dashboard"], port, "scheduler")
    yield f"tcp://127.0.0.1:{port}"
    _stop(proc)


@pytest.fixture(scope="module")
def cluster():
    """A scheduler with one worker (no nanny): ``(scheduler address, worker address)``."""
    sport, wport = _free_port(), _free_port()
    sched = _start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port",
                    str(sport), "--no-dashboard"], sport, "scheduler")
    address = f"tcp://127.0.0.1:{sport}"
    worker = _start(["distributed.cli.dask_worker", address, "--host", "127.0.0.1",
                     "--worker-port", str(wport), "--no-nanny", "--nthreads", "1",
                     "--no-dashboard"], wport, "worker")
    yield address, f"tcp://127.0.0.1:{wport}"
    _stop(worker, sched)


@pytest.fixture
def silent_listener():
    """A TCP listener on 127.0.0.1 that accepts connections and never says anything."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    held, stop = [], threading.Event()

    def serve():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                continue

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    stop.set()
    t.join(5)
    for c in held:
        c.close()
    srv.close()


def _fails_within(address, fragment, timeouts=FAST, guard=GUARD):
    t0 = time.monotonic()
    with pytest.raises(ValueError, match=fragment) as err:
        make_workers(dask=address, dask_timeouts=timeouts)
    assert time.monotonic() - t0 < guard
    assert len(str(err.value).splitlines()) == 1
    return str(err.value)


# -- the library ---------------------------------------------------------------------------------

@pytest.mark.parametrize("address, fragment", [
    ("not-an-address", "not a scheduler address.*missing port"),
    ("tcp://127.0.0.1", "not a scheduler address"),
    ("tcp://127.0.0.1:99999", r"port 99999 is outside \[1, 65535\]"),
    ("", "not a scheduler address"),
])
def test_a_malformed_address_is_rejected_before_any_connection(address, fragment):
    msg = _fails_within(address, fragment, guard=5.0)
    assert repr(address) in msg


def test_an_address_that_is_not_a_string_or_client_is_a_type_error():
    with pytest.raises(TypeError, match="dask=8786"):
        make_workers(dask=8786)


def test_a_closed_loopback_port_fails_at_once():
    # "unroutable" is tested as a closed loopback port: no traffic leaves this machine
    _fails_within(f"tcp://127.0.0.1:{_free_port()}", "nothing listens there", guard=5.0)


def test_a_listener_that_is_not_dask_fails_within_the_connect_timeout(silent_listener):
    _fails_within(silent_listener, "something listens there but no Dask scheduler answered "
                                   "within 1 s")


def test_a_worker_is_not_taken_for_a_scheduler(cluster):
    _, worker = cluster
    _fails_within(worker, "is not a Dask scheduler .it answered as Worker")


def test_a_scheduler_without_workers_fails_within_the_worker_timeout(scheduler):
    msg = _fails_within(scheduler, "has no worker after 2 s")
    assert f"dask worker {scheduler}" in msg


def test_timeouts_are_checked():
    with pytest.raises(ValueError, match=r"dask timeout connect=0 s is outside"):
        DaskTimeouts(connect=0)
    with pytest.raises(ValueError, match="dask timeout workers=nan"):
        DaskTimeouts(workers=float("nan"))
    with pytest.raises(TypeError, match="dask timeout workers='30'"):
        DaskTimeouts(workers="30")
    with pytest.raises(TypeError, match="must be a DaskTimeouts"):
        make_workers(dask="tcp://127.0.0.1:1", dask_timeouts=5)


class _NoWorkers:
    def scheduler_info(self):
        return {"workers": {}}


def test_workers_leaving_mid_campaign_end_the_wait():
    check = _worker_watch(_NoWorkers(), "tcp://127.0.0.1:1", timeout=0.2)
    check()                              # the first check starts the clock
    time.sleep(0.3)
    with pytest.raises(ValueError, match="every worker left and none joined within 0.2 s"):
        check()


def test_a_real_scheduler_runs_the_campaign_and_closes_quietly(cluster):
    address, _ = cluster
    with make_workers(dask=address, dask_timeouts=DaskTimeouts(connect=5.0)) as w:
        assert w.name == "dask" and w.capacity == 1
        assert w.submit(sum, (1, 2)).result(timeout=GUARD) == 3
    assert w.client.status == "closed"


# -- the command line: one line, exit 2, nothing at teardown ---------------------------------------

def _cli(*args, timeout=120):
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "sim.cli", *CLI, *args], capture_output=True,
                       text=True, timeout=timeout, env=ENV)
    return r, time.monotonic() - t0


def test_cli_not_an_address_prints_one_line_and_no_teardown_traceback(tmp_path):
    r, _ = _cli("--out", str(tmp_path), "--dask", "not-an-address")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "vereniki: error: --dask 'not-an-address' is not a scheduler address: missing port "
        "number in address 'not-an-address' (expected tcp://HOST:PORT)"], r.stderr


def test_cli_scheduler_without_workers_exits_2_within_the_worker_timeout(scheduler, tmp_path):
    r, elapsed = _cli("--out", str(tmp_path), "--dask", scheduler, "--dask-worker-timeout", "2")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "has no worker after 2 s" in lines[0], r.stderr
    assert elapsed < 60


def test_cli_campaign_on_dask_ends_without_a_traceback(cluster, tmp_path):
    address, _ = cluster
    r, _ = _cli("--out", str(tmp_path), "--dask", address)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr
    assert (tmp_path / "metrics.json").exists()


@pytest.mark.parametrize("option, value, message", [
    ("--dask-timeout", "-1", "argument --dask-timeout: -1 s is not allowed; it must be in "
                             "(0, 86400] s"),
    ("--dask-worker-timeout", "1e9", "argument --dask-worker-timeout: 1e+09 s is not allowed; "
                                     "it must be in (0, 86400] s"),
    ("--dask-timeout", "soon", "argument --dask-timeout: 'soon' is not a number"),
])
def test_cli_rejects_a_bad_timeout_in_one_line(option, value, message, capsys):
    assert cli_main([*CLI, "--dask", "tcp://127.0.0.1:1", option, value]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"vereniki: error: {message}"]


def test_cli_timeouts_reach_the_library():
    args = build_parser().parse_args([*CLI, "--dask-timeout", "3", "--dask-worker-timeout", "4"])
    assert dask_timeouts(args) == DaskTimeouts(connect=3.0, workers=4.0)
    assert dask_timeouts(build_parser().parse_args(CLI)) == DaskTimeouts()
