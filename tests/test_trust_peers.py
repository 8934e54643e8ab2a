"""Hostile and broken peers against the coordinator's hub (loopback only, no solvers): an
impostor that connects first, garbage and malformed multiparts, a valid result from an
anonymous peer, heartbeats under a dead component's name, peers without the CURVE key. Each is
dropped and counted while the real component keeps its role; a malformed message from the
authenticated component is still a fault named after it."""
from __future__ import annotations

import time

import msgpack
import numpy as np
import pytest
import zmq

from coupler.errors import ProtocolError
from coupler.protocol import PROTOCOL_VERSION, encode
from coupler.security import Credentials, RunKeys
from coupler.transport import Hub, Link


def hello(link: Link, role: str, token=None, v=PROTOCOL_VERSION):
    body = {"component": role, "pid": 1, "host": "h", "v": v}
    if token is not None:
        body["token"] = token
    link.send("hello", 0, body)


def raw_dealer(endpoint: str, identity: bytes, keys: tuple | None = None) -> zmq.Socket:
    """An anonymous DEALER; ``keys`` (server public, public, secret) makes it a CURVE client.
    Sends give up after 2 s (zmq.Again): a DEALER without a connected peer blocks in send."""
    s = zmq.Context.instance().socket(zmq.DEALER)
    s.setsockopt(zmq.LINGER, 0)
    s.setsockopt(zmq.SNDTIMEO, 2000)
    s.setsockopt(zmq.IDENTITY, identity)
    if keys is not None:
        s.curve_serverkey, s.curve_publickey, s.curve_secretkey = (k.encode() for k in keys)
    s.connect(endpoint)
    return s


def offer(sock: zmq.Socket, frames) -> bool:
    """Send ``frames`` from a peer the hub may refuse; False where the send timed out. A
    refused CURVE handshake leaves the DEALER no pipe to the hub, and its send then blocks
    (seen under load), which is the refusal itself: the message never reaches the hub."""
    try:
        sock.send_multipart(frames)
    except zmq.Again:
        return False
    return True


def recv_role(hub: Hub, timeout=3.0):
    peer, msg = hub.recv(timeout)
    return peer, msg


@pytest.fixture
def links():
    """Link(...) that the test's teardown closes even when the test fails: a link's heartbeat
    thread left running would end the test process (``os._exit(3)``) once the closed hub has
    been silent for its hang_timeout, taking the whole session's report with it."""
    made = []

    def make(*a, **k):
        made.append(Link(*a, **k))
        return made[-1]

    yield make
    for link in made:
        link.close(0)


@pytest.fixture(params=["ipc", "tcp-curve"])
def hub(request, tmp_path):
    keys = RunKeys.generate(curve=request.param == "tcp-curve")
    ep = f"ipc://{tmp_path}/hub" if request.param == "ipc" else "tcp://127.0.0.1:0"
    logged = []
    h = Hub(ep, heartbeat=0.05, hang_timeout=60.0, keys=keys, log=logged.append)
    h.logged = logged
    yield h
    h.close()


def test_impostor_first_cannot_take_the_role_nor_lock_out_the_real_one(hub, links):
    keys = hub.keys
    # the impostor connects first, with the role's name and a guessed token
    creds = keys.credentials("wave")
    bad = Credentials("wave", "0" * 32, creds.server_public, creds.public, creds.secret)
    impostor = links(hub.endpoint, "wave", heartbeat=None, credentials=bad)
    hello(impostor, "wave", bad.token)
    # the hub has taken the impostor's hello before the real one connects (two peers'
    # connections, each with its own handshake, deliver in no fixed order): dropped, no role
    deadline = time.monotonic() + 5.0
    while hub.dropped == 0 and time.monotonic() < deadline:
        with pytest.raises(TimeoutError):
            hub.recv(0.1)
    assert hub.dropped == 1 and len(hub.logged) == 1 and "role token" in hub.logged[0]
    real = links(hub.endpoint, "wave", heartbeat=0.05, hang_timeout=60.0, credentials=creds)
    hello(real, "wave", creds.token)
    peer, msg = recv_role(hub)
    assert (peer, msg.kind) == ("wave", "hello")
    assert hub.dropped == 1
    hub.send("wave", "init", 0, {"scene_text": "secret"})
    assert real.recv(3.0).body["scene_text"] == "secret"  # the real one got it
    with pytest.raises(TimeoutError):
        impostor.recv(0.3)  # the impostor got nothing
    # a later hello with the right token cannot take the role either
    second = links(hub.endpoint, "wave", heartbeat=None, credentials=creds)
    hello(second, "wave", creds.token)
    with pytest.raises(TimeoutError):
        hub.recv(0.5)
    assert hub.dropped == 2 and "already taken" in hub.logged[-1]
    for x in (impostor, real, second):
        x.close(0)


def test_malformed_and_anonymous_messages_are_noise(hub, links):
    keys = hub.keys
    c = keys.credentials("ice")
    ice = links(hub.endpoint, "ice", heartbeat=None, credentials=c)
    hello(ice, "ice", c.token)
    assert recv_role(hub)[0] == "ice"
    anon_keys = None
    if keys.curve:  # an anonymous peer holding a valid client key (the worst case)
        anon_keys = (c.server_public, c.public, c.secret)
    anon = raw_dealer(hub.endpoint, b"anon", anon_keys)
    header = lambda kind, **kw: msgpack.packb({"v": PROTOCOL_VERSION, "kind": kind, "t": 0,
                                               "seq": 0, "body": {}, "arrays": [], **kw})
    attacks = [
        [b"\xff\x00garbage"],                                      # not msgpack
        encode("hello", 0, {"component": "ice", "v": 99}),         # wrong version, no token
        [header("result", arrays=[["ice/z_t", "float64", [10 ** 12]]])],  # oversize declared array
        [header("result", arrays=[["ice/z_t", "float64", [4]]]), b"\x00" * 8],  # 8 of 32 bytes
        encode("result", 0, {"component": "ice\x00x"}, {"ice/z_t": np.zeros(3)}),  # valid result
    ]
    for frames in attacks:
        anon.send_multipart([bytes(f) if not isinstance(f, bytes) else f for f in frames])
    with pytest.raises(TimeoutError):
        hub.recv(1.0)
    assert hub.dropped == len(attacks)
    assert len(hub.logged) == 1  # logged once for the peer, counted every time
    # the run goes on: the real component is still heard
    ice.send("result", 0, {}, {"ice/z_t": np.ones(2)})
    peer, msg = recv_role(hub)
    assert peer == "ice" and msg.arrays["ice/z_t"].tolist() == [1.0, 1.0]
    # a malformed message from the authenticated component is its fault, named
    ice._sock.send_multipart([b"\xff\x00garbage"])
    with pytest.raises(ProtocolError, match="from the ice component"):
        hub.recv(3.0)
    anon.close(0)
    ice.close(0)


def test_heartbeats_count_only_from_the_role_holder(hub, links):
    c = hub.keys.credentials("ice")
    ice = links(hub.endpoint, "ice", heartbeat=0.05, hang_timeout=60.0, credentials=c)
    hello(ice, "ice", c.token)
    assert recv_role(hub)[0] == "ice"
    time.sleep(0.3)
    hub.service()
    assert hub.silent_for("ice") < 0.3
    ice.close(0)  # the real ice component is gone ...
    keys = (c.server_public, c.public, c.secret) if hub.keys.curve else None
    fakes = [raw_dealer(hub.endpoint, ident, keys) for ident in (b"ice.hb", b"ice~0000.hb")]
    beat = encode("heartbeat", 0)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.0:  # ... and fake beats keep coming under its name
        for f in fakes:
            f.send_multipart(beat)
        hub.service()
        time.sleep(0.05)
    assert hub.silent_for("ice") > 0.9  # they do not hide its death
    for f in fakes:
        f.close(0)


def test_curve_refuses_peers_without_the_run_key(tmp_path, links):
    keys = RunKeys.generate(curve=True)
    logged = []
    with Hub("tcp://127.0.0.1:0", keys=keys, log=logged.append) as hub:
        plain = raw_dealer(hub.endpoint, b"plain")  # no CURVE at all
        offer(plain, encode("hello", 0, {"component": "ice"}))
        pub, sec = zmq.curve_keypair()
        stranger = raw_dealer(hub.endpoint, b"stranger",
                              (keys.server[0], pub.decode(), sec.decode()))
        offer(stranger, encode("hello", 0, {"component": "ice", "token": keys.tokens["ice"]}))
        with pytest.raises(TimeoutError):
            hub.recv(1.0)
        assert hub._auth.denied >= 1 and any("unknown CURVE key" in m for m in logged)
        # the wave key cannot claim the ice role, even with the ice token
        w = keys.credentials("wave")
        cross = links(hub.endpoint, "ice", heartbeat=None,
                      credentials=Credentials("ice", keys.tokens["ice"], w.server_public,
                                              w.public, w.secret))
        hello(cross, "ice", keys.tokens["ice"])
        with pytest.raises(TimeoutError):
            hub.recv(1.0)
        assert any("another key" in m for m in logged)
        c = keys.credentials("ice")
        ice = links(hub.endpoint, "ice", heartbeat=None, credentials=c)
        hello(ice, "ice", c.token)
        assert hub.recv(3.0)[0] == "ice"
        for s in (plain, stranger):
            s.close(0)
        for x in (cross, ice):
            x.close(0)


def test_keygen_files_are_private_and_a_wrong_role_key_is_refused(tmp_path):
    import stat

    from conftest import run_cli

    r = run_cli("keygen", tmp_path / "keys", timeout=60)
    assert r.returncode == 0, r.stderr
    files = sorted(p.name for p in (tmp_path / "keys").iterdir())
    assert files == ["coordinator.key", "ice.key", "wave.key"]
    for p in (tmp_path / "keys").iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o600
    coord = RunKeys.load(str(tmp_path / "keys" / "coordinator.key"))
    wave = Credentials.find(str(tmp_path / "keys" / "wave.key"))
    assert coord.role_of_key(wave.public) == "wave" and coord.check_token("wave", wave.token)
    assert not coord.check_token("ice", wave.token)
    assert wave.server_public == coord.server[0] and coord.clients["wave"][1] is None
    r = run_cli("component", "ice", "--coordinator", "tcp://127.0.0.1:1", "--keyfile",
                tmp_path / "keys" / "wave.key", timeout=60)
    assert r.returncode == 2 and "the key file is for the wave component" in r.stderr
    bad = tmp_path / "bad.key"
    bad.write_text("not json")
    r = run_cli("component", "ice", "--coordinator", "tcp://127.0.0.1:1", "--keyfile", bad,
                timeout=60)
    assert r.returncode == 2 and "not a component key file" in r.stderr


def test_a_second_zap_handler_waits_for_the_first_to_release_the_endpoint():
    """A context has one ZAP endpoint: a hub's handler started while the previous one still
    holds it (closing, or not yet collected) binds once it is released, within the wait
    (here the first is stopped 0.3 s later), and gives EADDRINUSE when it is not."""
    import threading

    import zmq

    from coupler.security import Authenticator

    ctx = zmq.Context()
    keys = RunKeys.generate(curve=True)
    first = Authenticator(ctx, keys)
    try:
        from zmq.auth.thread import ThreadAuthenticator
        with pytest.raises(zmq.ZMQError) as err:
            Authenticator._start(ThreadAuthenticator, ctx, wait=0.2)
        assert err.value.errno == zmq.EADDRINUSE
        timer = threading.Timer(0.3, first.stop)
        timer.start()
        second = Authenticator(ctx, keys)
        timer.join()
        second.stop()
    finally:
        first.stop()
        ctx.term()
