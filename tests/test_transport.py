"""coupler.transport: Hub/Link over ipc and tcp, deadlines, heartbeats, watchdog, bad peers."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import msgpack
import numpy as np
import pytest
import zmq

from coupler.errors import ComponentFailure, ProtocolError
from coupler.protocol import encode
from coupler.transport import Hub, Link

# A component stand-in: connects, says hello, echoes every message back until "stop".
_ECHO = r"""
import sys
from coupler.transport import Link
ep, name, hb, hang = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
link = Link(ep, name, heartbeat=hb, hang_timeout=hang)
link.send("hello", 0, {"component": name, "v": 1})
while True:
    try:
        m = link.recv(60.0)
    except TimeoutError:
        continue
    if m.kind == "stop":
        link.send("final", m.t, {})
        link.close()
        sys.exit(0)
    link.send("result", m.t, m.body, m.arrays)
"""


@pytest.fixture
def ipc_dir():
    d = tempfile.mkdtemp(prefix="wi-", dir="/tmp")  # short: ipc paths are limited to ~107
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture(params=["ipc", "tcp"])
def endpoint(request, ipc_dir):
    return f"ipc://{ipc_dir}/hub" if request.param == "ipc" else "tcp://127.0.0.1:0"


def _spawn(ep, name, hb=0.1, hang=30.0):
    return subprocess.Popen([sys.executable, "-c", _ECHO, ep, name, str(hb), str(hang)],
                            stderr=subprocess.PIPE, text=True)


def _recv_kind(hub, kind, timeout=20.0):
    """Receive until a message of ``kind`` arrives (heartbeats are answered meanwhile)."""
    end = time.monotonic() + timeout
    while True:
        peer, m = hub.recv(max(end - time.monotonic(), 0.01))
        if m.kind == kind:
            return peer, m


def _serve(hub, seconds):
    """Keep answering heartbeats for ``seconds``, failing on any other message."""
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        try:
            peer, m = hub.recv(left)
        except TimeoutError:
            return
        raise AssertionError(f"unexpected {m.kind} from {peer}")


def _stop(proc):
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=10)
    if proc.stderr and not proc.stderr.closed:
        proc.stderr.close()


def test_hub_and_link_exchange_both_ways(endpoint):
    with Hub(endpoint) as hub:
        if endpoint.startswith("tcp"):
            assert hub.endpoint.startswith("tcp://127.0.0.1:") and not hub.endpoint.endswith(":0")
        else:
            assert hub.endpoint == endpoint
        link = Link(hub.endpoint, "ice", heartbeat=0.05, hang_timeout=60.0)
        try:
            link.send("hello", 0, {"component": "ice", "v": 1})
            peer, m = hub.recv(5.0)
            assert (peer, m.kind, m.body["component"]) == ("ice", "hello", "ice")
            eta = np.linspace(-1.0, 1.0, 100_001)
            cells = np.arange(7, dtype=np.int64)
            for k in range(3):
                hub.send(peer, "advance", 1000 * k, {"t0": k, "nsub": 3},
                         {"eta": eta * k, "cells": cells})
                got = link.recv(5.0)
                assert (got.kind, got.t, got.seq, got.body) == ("advance", 1000 * k, k,
                                                               {"t0": k, "nsub": 3})
                assert np.array_equal(got.arrays["eta"], eta * k)
                link.send("result", got.t, {"dt_next": 0.1}, {"z_t": got.arrays["eta"][::2]})
                peer, back = _recv_kind(hub, "result")
                assert back.seq == k + 1 and back.t == 1000 * k
                assert np.array_equal(back.arrays["z_t"], eta[::2] * k)
            time.sleep(0.2)
            hub.service()  # answers the beats that came in meanwhile
            assert hub.silent_for("ice") < 0.2
            assert hub.peers() == ["ice"]
            assert hub.silent_for("wave") == float("inf")
        finally:
            link.close()


def test_service_answers_heartbeats_and_keeps_messages_in_order(ipc_dir):
    with Hub(f"ipc://{ipc_dir}/hub") as hub:
        link = Link(hub.endpoint, "ice", heartbeat=0.05, hang_timeout=60.0)
        try:
            for k in range(3):
                link.send("result", k, {"k": k})
            time.sleep(0.3)
            hub.service()
            assert hub.silent_for("ice") < 0.2
            assert [hub.recv(0.0)[1].t for _ in range(3)] == [0, 1, 2]
            with pytest.raises(TimeoutError):
                hub.recv(0.05)
        finally:
            link.close()


def test_recv_timeouts_respect_the_deadline(endpoint):
    with Hub(endpoint) as hub:
        t0 = time.monotonic()
        with pytest.raises(TimeoutError, match="no message reached the coordinator in 0.3 s"):
            hub.recv(0.3)
        assert 0.29 <= time.monotonic() - t0 < 1.0
        link = Link(hub.endpoint, "wave", heartbeat=0.02, hang_timeout=60.0)
        try:
            t0 = time.monotonic()
            with pytest.raises(TimeoutError):  # heartbeats keep arriving; still times out
                hub.recv(0.3)
            assert 0.29 <= time.monotonic() - t0 < 1.0
            t0 = time.monotonic()
            with pytest.raises(TimeoutError, match="wave: no message from the coordinator"):
                link.recv(0.2)
            assert 0.19 <= time.monotonic() - t0 < 0.9
        finally:
            link.close()


def test_send_to_unknown_peer_names_it(endpoint):
    with Hub(endpoint) as hub:
        with pytest.raises(ComponentFailure, match="peer 'ghost': not connected"):
            hub.send("ghost", "stop", 0)


def test_echo_component_in_subprocess_and_clean_stop(endpoint):
    with Hub(endpoint) as hub:
        proc = _spawn(hub.endpoint, "wave")
        try:
            peer, m = _recv_kind(hub, "hello")
            a = np.random.default_rng(1).random((300, 400))
            hub.send(peer, "advance", 42, {"k": 1}, {"a": a})
            _, r = _recv_kind(hub, "result")
            assert r.t == 42 and r.arrays["a"].tobytes() == a.tobytes()
            hub.send(peer, "stop", 43)
            _, f = _recv_kind(hub, "final")
            assert f.t == 43
            assert proc.wait(timeout=10) == 0
        finally:
            _stop(proc)


def test_watchdog_ends_component_when_hub_goes_away(endpoint):
    hang = 1.0
    hub = Hub(endpoint)
    proc = _spawn(hub.endpoint, "ice", hb=0.1, hang=hang)
    try:
        _recv_kind(hub, "hello")
        _serve(hub, 0.3)
        hub.close()
        t0 = time.monotonic()
        rc = proc.wait(timeout=hang + 2.0)
        assert rc == 3
        assert time.monotonic() - t0 < hang + 2.0
        assert "waveice ice: coordinator silent for" in proc.stderr.read()
    finally:
        hub.close()
        _stop(proc)


def test_watchdog_exits_even_when_its_stderr_reader_is_gone(ipc_dir):
    # the coordinator that read the component's stderr died with the hub: EPIPE on the write
    hang = 1.0
    hub = Hub(f"ipc://{ipc_dir}/hub")
    proc = _spawn(hub.endpoint, "wave", hb=0.1, hang=hang)
    try:
        _recv_kind(hub, "hello")
        proc.stderr.close()
        hub.close()
        assert proc.wait(timeout=hang + 2.0) == 3
    finally:
        hub.close()
        _stop(proc)


def test_silent_for_grows_for_a_stopped_peer_only(ipc_dir):
    with Hub(f"ipc://{ipc_dir}/hub") as hub:
        live = _spawn(hub.endpoint, "live", hb=0.05)
        frozen = _spawn(hub.endpoint, "frozen", hb=0.05, hang=1.0)
        try:
            _recv_kind(hub, "hello")
            _recv_kind(hub, "hello")
            _serve(hub, 0.3)
            assert hub.silent_for("live") < 0.3 and hub.silent_for("frozen") < 0.3
            os.kill(frozen.pid, signal.SIGSTOP)
            _serve(hub, 1.2)
            assert hub.silent_for("frozen") > 1.0
            assert hub.silent_for("live") < 0.4
            os.kill(frozen.pid, signal.SIGCONT)
            _serve(hub, 0.3)
            assert hub.silent_for("frozen") < 0.3  # beats again once resumed
            # stopped for longer than its hang_timeout, yet the hub is alive: it must not exit
            _serve(hub, 1.0)
            assert frozen.poll() is None
        finally:
            if frozen.poll() is None:
                os.kill(frozen.pid, signal.SIGCONT)
            _stop(live)
            _stop(frozen)


def test_malformed_multipart_from_raw_dealer_then_hub_keeps_working(endpoint):
    with Hub(endpoint, max_bytes=100_000) as hub:
        ctx = zmq.Context.instance()
        rogue = ctx.socket(zmq.DEALER)
        rogue.setsockopt(zmq.IDENTITY, b"rogue")
        rogue.setsockopt(zmq.LINGER, 0)
        rogue.connect(hub.endpoint)
        link = Link(hub.endpoint, "wave", heartbeat=0.05, hang_timeout=60.0)
        try:
            rogue.send_multipart([b"\xc1 not msgpack"])
            with pytest.raises(ProtocolError, match="peer 'rogue': header is not valid msgpack"):
                hub.recv(5.0)
            truncated = encode("result", 0, None, {"eta": np.zeros(10)})
            rogue.send_multipart([truncated[0], truncated[1].tobytes()[:40]])
            with pytest.raises(ProtocolError, match="peer 'rogue': .*needs 80 bytes .* has 40"):
                hub.recv(5.0)
            rogue.send_multipart(truncated[:1])
            with pytest.raises(ProtocolError, match=r"peer 'rogue': .*lists 1 array\(s\) but 0"):
                hub.recv(5.0)
            old = msgpack.packb({"v": 9, "kind": "hello", "t": 0, "seq": 0, "body": {},
                                 "arrays": []})
            rogue.send_multipart([old])
            with pytest.raises(ProtocolError, match="peer 'rogue': hello: peer speaks protocol "
                                                    "version 9, this coupler speaks version 1"):
                hub.recv(5.0)
            # one frame above zmq.MAXMSGSIZE: zmq drops the rogue, the hub never sees it
            rogue.send_multipart([truncated[0], np.zeros(20_000).tobytes()])
            with pytest.raises(TimeoutError):
                _recv_kind(hub, "result", timeout=0.5)
            link.send("result", 5, {"ok": True}, {"x": np.arange(3.0)})
            peer, m = _recv_kind(hub, "result")
            assert peer == "wave" and m.body == {"ok": True} and m.arrays["x"][2] == 2.0
        finally:
            link.close()
            rogue.close(0)


def test_link_rejects_malformed_message_from_coordinator(ipc_dir):
    ctx = zmq.Context.instance()
    router = ctx.socket(zmq.ROUTER)
    router.setsockopt(zmq.LINGER, 0)
    router.bind(f"ipc://{ipc_dir}/raw")
    link = Link(f"ipc://{ipc_dir}/raw", "ice", heartbeat=None)
    try:
        link.send("hello", 0)
        ident, _ = router.recv_multipart()
        router.send_multipart([ident, b"\x92\x01\x02"])
        with pytest.raises(ProtocolError, match="ice: from the coordinator: header is not a map"):
            link.recv(5.0)
    finally:
        link.close(linger=0)
        router.close(0)


_SIGINT = r"""
import signal, sys, threading, time
# Ctrl-C as an interactive Python has it, whatever this process inherited from the test run
# (a disposition or a mask some earlier test in the same pytest process left behind)
inherited = (signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, []))
signal.signal(signal.SIGINT, signal.default_int_handler)
signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
print("inherited SIGINT handler and mask:", inherited, file=sys.stderr, flush=True)
from coupler.transport import Hub
hub = Hub(sys.argv[1])
if sys.argv[2] == "other-thread":
    # the signal reaches a thread that sleeps, not the receive blocked in the main thread
    threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
try:
    print(hub.endpoint, flush=True)
    hub.recv(30.0)
except KeyboardInterrupt:
    sys.exit(130)
"""


@pytest.mark.parametrize("taken_by", ["main-thread", "other-thread"])
def test_ctrl_c_interrupts_a_waiting_hub(ipc_dir, taken_by):
    """Ctrl-C ends a hub waiting 30 s for a message, also where the signal is delivered to
    another thread than the blocked receive (the wait returns to Python every 0.5 s)."""
    proc = subprocess.Popen([sys.executable, "-c", _SIGINT, "ipc://hub.sock", taken_by],
                            cwd=ipc_dir, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == f"ipc://{os.path.realpath(ipc_dir)}/hub.sock"
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        # the hub waits 30 s for a message: ending well before that is Ctrl-C's doing (the
        # margin allows for a loaded machine)
        assert proc.wait(timeout=20) == 130
        assert time.monotonic() - t0 < 10.0
    finally:
        proc.stdout.close()
        _stop(proc)


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="endpoint 'udp://x:1'"):
        Hub("udp://x:1")
    with pytest.raises(ValueError, match="tcp endpoints need a port"):
        Link("tcp://127.0.0.1", "wave")
    with pytest.raises(ValueError, match="link name 'wave.hb'"):
        Link("tcp://127.0.0.1:1", "wave.hb")
    with pytest.raises(ValueError, match="0 < heartbeat < hang_timeout"):
        Link("tcp://127.0.0.1:1", "wave", heartbeat=2.0, hang_timeout=1.0)
    with Hub("tcp://127.0.0.1:0") as hub:
        with pytest.raises(OSError, match=f"cannot bind the coordinator's hub to "
                                          f"'{hub.endpoint}': Address already in use"):
            Hub(hub.endpoint)
