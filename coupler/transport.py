"""ZeroMQ transport: a ROUTER hub in the coordinator, a DEALER link in each component.

Same code over ``ipc://path`` (one node) and ``tcp://host:port`` (several nodes); messages are
``coupler.protocol`` multiparts sent zero-copy. Every receive has a deadline (``TimeoutError``).

Heartbeats (docs/architecture.md, "Transport"): each ``Link`` runs a daemon thread with its own
DEALER (identity ``<name>.hb``; zmq sockets are not thread-safe) that sends a ``heartbeat``
every ``heartbeat`` seconds. The hub answers each one at once, from inside ``recv`` (which keeps
answering while it waits) or ``service``, and records the time (``silent_for``). If the hub
has not answered for ``hang_timeout`` seconds, the link thread writes
``waveice <name>: coordinator silent for X s, exiting`` to stderr and ends its process with
``os._exit(3)``: no component outlives its coordinator. A component that was itself stopped
(SIGSTOP, a suspended machine) judges the hub afresh when it runs again. Consequence for the
coordinator: call ``hub.recv`` or ``hub.service()`` at least every ``hang_timeout`` seconds.

API (as the architecture page states, plus the additions marked +):

- ``Hub(endpoint, *, heartbeat=0.5, hang_timeout=5.0, max_bytes=DEFAULT_MAX_BYTES)``;
  ``hub.endpoint`` the connectable address (``tcp://host:0`` picks a free port; a wildcard host
  is reported as this machine's host name; a relative ipc path is made absolute);
  ``hub.send(peer, kind, t, body=None, arrays=None)`` (returns the sent frames +, for the
  exchange record); ``hub.recv(timeout) -> (peer, Message)``;
  ``hub.silent_for(peer)``; ``hub.peers()``; ``hub.service()`` + (answer heartbeats now, keep
  other messages for ``recv``); ``hub.close(linger=0.0)``; context manager +.
- ``Link(endpoint, name, *, heartbeat=0.5, hang_timeout=5.0, max_bytes=DEFAULT_MAX_BYTES)``;
  ``link.send(kind, t, body=None, arrays=None)`` (returns the frames +);
  ``link.recv(timeout) -> Message``; ``link.close(linger=1.0)``; context manager +.
  ``heartbeat=None`` + starts no watchdog thread (a replay against a record has no coordinator).

Roles (``Hub(..., keys=security.RunKeys)``, ``Link(..., credentials=security.Credentials)``):
the link takes the identity ``<name>~<random hex>`` and its hello carries the role token; the
hub binds the role to the identity that presented a valid token (and, with CURVE, to the
admitted client key), answers to the role name from then on, and counts heartbeats only from
``<that identity>.hb``. Messages from any other peer, with a wrong token, for a taken role,
under another key or that do not decode are dropped (``hub.dropped``), logged once per peer
through ``log``. With CURVE keys the hub is a CURVE server and a ZAP handler admits only the
run's client keys.

Errors: a malformed message raises ``ProtocolError`` naming the peer (the hub has consumed it
and keeps working); a ``hello`` in another protocol version raises ``ProtocolError`` from
``Hub.recv``; sending to a peer that is not connected, or that does not take the message within
``hang_timeout`` s, raises ``ComponentFailure`` naming the peer. ``zmq.MAXMSGSIZE`` is set to
``max_bytes`` on every socket, so ZeroMQ itself drops a peer that sends one oversize frame.

Linger: the hub closes with linger 0; a link closes with a bounded linger (1 s by default) so
that its last message (``final``) still leaves when the process exits right after, and nothing
blocks for longer. The watchdog socket always uses linger 0.
"""
from __future__ import annotations

import os
import secrets
import socket as _socket
import sys
import threading
import time
from collections import deque

import zmq

from .errors import ComponentFailure, ProtocolError
from .protocol import DEFAULT_MAX_BYTES, Message, check_version, decode, encode

HB_SUFFIX = ".hb"
_HB_SUFFIX_B = HB_SUFFIX.encode()
_SLICE_S = 0.05  # the watchdog wakes at least this often to notice close()
_STALL_S = 1.0  # a longer gap between two wake-ups means this process was not running
#: a blocking receive returns to Python at least this often (s), so that a signal (Ctrl-C)
#: is acted on within it even where it did not interrupt the blocked C call
_WAIT_SLICE_S = 0.5


def _context() -> zmq.Context:
    """The process's single zmq context (pyzmq makes a fresh one after a fork)."""
    return zmq.Context.instance()


def _check_endpoint(endpoint: str) -> str:
    if not isinstance(endpoint, str) or not endpoint.startswith(("ipc://", "tcp://")):
        raise ValueError(f"endpoint {endpoint!r}: expected 'ipc://PATH' or 'tcp://HOST:PORT'")
    if endpoint.startswith("tcp://") and ":" not in endpoint[6:]:
        raise ValueError(f"endpoint {endpoint!r}: tcp endpoints need a port (0 for any free)")
    return endpoint


def _ms(seconds: float) -> int:
    return max(0, int(seconds * 1000.0 + 0.999))


_SNDMORE = int(zmq.SNDMORE)  # plain ints: enum arithmetic costs microseconds per frame
_NOBLOCK = int(zmq.NOBLOCK)


def _send_frames(sock: zmq.Socket, frames: list, ident: bytes | None = None) -> None:
    """One multipart, arrays zero-copy (pyzmq copies frames under its copy_threshold)."""
    if ident is not None:
        sock.send(ident, _SNDMORE)
    last = len(frames) - 1
    for i, f in enumerate(frames):
        sock.send(f, _SNDMORE if i < last else 0, copy=False)


class _Receiver:
    """Blocking multipart receive with a deadline through RCVTIMEO (set only when it changes):
    one C call per frame, no poller and no exception on the common path. A long wait is cut
    into slices of ``_WAIT_SLICE_S``: Python runs its signal handlers between two of them."""

    def __init__(self, sock: zmq.Socket):
        self.sock = sock
        self.timeo = None

    def __call__(self, timeout: float):
        deadline = time.monotonic() + timeout
        while True:
            ms = _ms(min(max(deadline - time.monotonic(), 0.0), _WAIT_SLICE_S))
            if ms != self.timeo:
                self.sock.setsockopt(zmq.RCVTIMEO, ms)
                self.timeo = ms
            try:
                f = self.sock.recv(0, copy=False)
                break
            except zmq.Again:
                if time.monotonic() >= deadline:
                    return None
        parts = [f]
        while f.more:
            f = self.sock.recv(0, copy=False)
            parts.append(f)
        return parts


class Hub:
    """The coordinator's ROUTER socket (see the module docstring). ``heartbeat`` is the links'
    beat period, kept for reference (the hub only answers beats); ``hang_timeout`` bounds a
    blocked send; ``max_bytes`` limits one message (``zmq.MAXMSGSIZE`` and ``decode``)."""

    def __init__(self, endpoint: str, *, heartbeat: float = 0.5, hang_timeout: float = 5.0,
                 max_bytes: int = DEFAULT_MAX_BYTES, keys=None, log=None):
        _check_endpoint(endpoint)
        self.heartbeat = heartbeat
        self.hang_timeout = hang_timeout
        self.max_bytes = max_bytes
        self.keys = keys  # security.RunKeys: roles by token (and CURVE key); None: by identity
        self.log = log or (lambda s: print(s, file=sys.stderr, flush=True))
        self.dropped = 0  # messages from peers without a role, unauthenticated or undecodable
        self._noted: set = set()
        self._bound: dict[bytes, str] = {}  # identity -> role (with keys)
        self._ident: dict[str, bytes] = {}  # role -> identity (with keys)
        self._auth = None
        self._sock = _context().socket(zmq.ROUTER)
        if keys is not None and keys.curve:
            from .security import Authenticator

            self._auth = Authenticator(_context(), keys, self.log)
            self._sock.setsockopt(zmq.ZAP_DOMAIN, Authenticator.DOMAIN.encode())
            self._sock.curve_secretkey = keys.server[1].encode()
            self._sock.curve_server = True
        self._sock.setsockopt(zmq.LINGER, 0)
        self._sock.setsockopt(zmq.ROUTER_MANDATORY, 1)
        self._sock.setsockopt(zmq.MAXMSGSIZE, int(max_bytes))
        self._sock.setsockopt(zmq.SNDTIMEO, _ms(hang_timeout))
        bind = endpoint
        if endpoint.startswith("ipc://") and not endpoint[6:].startswith(("/", "@")):
            bind = "ipc://" + os.path.abspath(endpoint[6:])  # connectable from any cwd
        if endpoint.startswith("tcp://") and endpoint.rsplit(":", 1)[1] == "0":
            bind = endpoint.rsplit(":", 1)[0] + ":*"
        try:
            self._sock.bind(bind)
        except zmq.ZMQError as e:
            self._sock.close(0)
            if self._auth is not None:
                self._auth.stop()
            raise OSError(f"cannot bind the coordinator's hub to {endpoint!r}: {e}") from None
        last = self._sock.getsockopt(zmq.LAST_ENDPOINT).decode()
        if last.startswith("tcp://"):
            host, port = last[6:].rsplit(":", 1)
            if host in ("0.0.0.0", "[::]", "*"):
                last = f"tcp://{_socket.gethostname()}:{port}"
        self._endpoint = last
        self._seen: dict[str, float] = {}
        self._seq: dict[bytes, int] = {}
        self._queue: deque = deque()
        self._recv = _Receiver(self._sock)
        self._hb_reply = encode("heartbeat", 0)
        self._closed = False

    @property
    def endpoint(self) -> str:
        """The address components connect to (real port when bound with port 0)."""
        return self._endpoint

    # ---------------------------------------------------------------------------- receiving

    def _take(self, frames) -> bool:
        """Heartbeats are answered here (True); anything else is for the caller (False)."""
        ident = frames[0].bytes
        if ident.endswith(_HB_SUFFIX_B):
            base = ident[:-len(_HB_SUFFIX_B)]
            if self.keys is None:
                self._seen[base.decode(errors="replace")] = time.monotonic()
            else:  # only the beats of the connection holding a role count
                role = self._bound.get(base)
                if role is not None and self._key_ok(frames, role):
                    self._seen[role] = time.monotonic()
            try:
                self._sock.send_multipart([ident, *self._hb_reply], flags=_NOBLOCK)
            except zmq.ZMQError:
                pass  # the watchdog went away between its beat and our answer
            return True
        return False

    def service(self) -> None:
        """Answer every waiting heartbeat now without blocking; other messages are kept, in
        order, for the next ``recv``."""
        while True:
            try:
                frames = self._sock.recv_multipart(flags=zmq.NOBLOCK, copy=False)
            except zmq.Again:
                return
            if not self._take(frames):
                self._queue.append(frames)

    def recv(self, timeout: float) -> tuple[str, Message]:
        """Next message from any component as ``(peer name, Message)``, answering heartbeats
        while waiting. Raises ``TimeoutError`` after ``timeout`` seconds without one and
        ``ProtocolError`` (naming the peer) for a malformed message or a ``hello`` in another
        protocol version."""
        deadline = time.monotonic() + timeout
        while True:
            if self._queue:
                frames = self._queue.popleft()
            else:
                frames = self._recv(max(deadline - time.monotonic(), 0.0))
                if frames is None:
                    raise TimeoutError(f"no message reached the coordinator in {timeout:g} s")
                if self._take(frames):
                    continue
            got = self._accept(frames) if self.keys is not None else self._plain(frames)
            if got is not None:
                return got

    def _plain(self, frames):
        """Without keys: the peer is its identity."""
        ident = frames[0].bytes
        peer = ident.decode(errors="replace")
        self._seen[peer] = time.monotonic()
        try:
            msg = decode(frames[1:], max_bytes=self.max_bytes)
            if msg.kind == "hello":
                check_version(msg)
        except ProtocolError as e:
            raise ProtocolError(f"from peer {peer!r}: {e}") from None
        return peer, msg

    def _key_ok(self, frames, role: str) -> bool:
        """With CURVE: the frames came over a connection authenticated with ``role``'s key."""
        if not self.keys.curve:
            return True
        try:
            user = frames[-1].get("User-Id")
        except (zmq.ZMQError, AttributeError):
            return False
        return self.keys.role_of_key(user) == role

    def _drop(self, ident: bytes, why: str) -> None:
        """Count a message that is noise (module docstring), log it once per peer."""
        self.dropped += 1
        if ident not in self._noted:
            self._noted.add(ident)
            self.log(f"waveice: ignored a message from peer {ident[:24]!r}: {why} (further "
                     f"ones from it are counted, not shown)")

    def _accept(self, frames):
        """With keys: a bound peer's message as (role, msg), a malformed one a ProtocolError
        naming the role; a hello with a valid token binds its connection to the role; anything
        else is dropped (None)."""
        ident = frames[0].bytes
        role = self._bound.get(ident)
        if role is not None:
            if not self._key_ok(frames, role):
                self._drop(ident, f"not signed with the {role} key")
                return None
            self._seen[role] = time.monotonic()
            try:
                return role, decode(frames[1:], max_bytes=self.max_bytes)
            except ProtocolError as e:
                raise ProtocolError(f"from the {role} component: {e}") from None
        try:
            msg = decode(frames[1:], max_bytes=self.max_bytes)
        except ProtocolError as e:
            self._drop(ident, f"undecodable ({e})")
            return None
        body = msg.body if isinstance(msg.body, dict) else {}
        role = body.get("component")
        if msg.kind != "hello" or not self.keys.check_token(role, body.get("token")):
            self._drop(ident, f"'{msg.kind}' without a valid role token")
            return None
        if role in self._ident or not self._key_ok(frames, role):
            self._drop(ident, f"hello for the {role} role, "
                       + ("already taken" if role in self._ident else "with another key"))
            return None
        try:
            check_version(msg)
        except ProtocolError as e:
            raise ProtocolError(f"from the {role} component: {e}") from None
        self._bound[ident], self._ident[role] = role, ident
        self._seen[role] = time.monotonic()
        return role, msg

    # ------------------------------------------------------------------------------ sending

    def send(self, peer: bytes | str, kind: str, t: int, body=None, arrays=None) -> list:
        """Send one message to ``peer`` (zero-copy); returns its frames (without the peer's
        identity) for the record. Do not modify the arrays in place afterwards."""
        ident = self._ident.get(peer) if isinstance(peer, str) else None
        if ident is None:
            ident = peer.encode() if isinstance(peer, str) else bytes(peer)
        seq = self._seq.get(ident, 0)
        frames = encode(kind, t, body, arrays, seq=seq)
        try:
            _send_frames(self._sock, frames, ident)
        except zmq.Again:
            raise ComponentFailure(
                f"peer {peer if isinstance(peer, str) else ident.decode(errors='replace')!r} "
                f"did not take the {kind} message "
                f"within {self.hang_timeout:g} s (hung or not reading)") from None
        except zmq.ZMQError as e:
            if e.errno == zmq.EHOSTUNREACH:
                raise ComponentFailure(
                    f"cannot send {kind} to peer "
                    f"{peer if isinstance(peer, str) else ident.decode(errors='replace')!r}: not "
                    f"connected to the hub (died, or never connected)") from None
            raise
        self._seq[ident] = seq + 1
        return frames

    # ---------------------------------------------------------------------------- liveness

    def silent_for(self, peer: bytes | str) -> float:
        """Seconds since ``peer``'s last message or heartbeat; ``inf`` if never heard from."""
        name = peer.decode() if isinstance(peer, bytes) else peer
        seen = self._seen.get(name)
        return float("inf") if seen is None else time.monotonic() - seen

    def peers(self) -> list[str]:
        """Names of every component heard from (on either channel), sorted."""
        return sorted(self._seen)

    def close(self, linger: float = 0.0) -> None:
        """Close the socket (pending messages are dropped after ``linger`` seconds)."""
        if not self._closed:
            self._closed = True
            self._sock.close(linger=_ms(linger))
            if self._auth is not None:
                self._auth.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _exit_process(message: str, code: int = 3) -> None:
    """Write ``message`` to stderr and end the process with ``code`` whatever stderr is: a pipe
    whose reader died with the coordinator (EPIPE) or a full one (a write that blocks; a timer
    thread exits after 1 s) must not keep the component alive."""
    threading.Timer(1.0, os._exit, (code,)).start()
    try:
        os.write(2, message.encode())
    except OSError:
        pass
    finally:
        os._exit(code)


class Link:
    """A component's DEALER socket to the hub, with the heartbeat watchdog thread (see the
    module docstring)."""

    def __init__(self, endpoint: str, name: str, *, heartbeat: float | None = 0.5,
                 hang_timeout: float = 5.0, max_bytes: int = DEFAULT_MAX_BYTES,
                 connect_timeout: float | None = None, credentials=None):
        """``connect_timeout``: how long to wait for the hub's first answer (default
        ``hang_timeout``); a component started by hand before its coordinator needs longer.
        ``credentials`` (``security.Credentials``): the role token (``token``, for the
        hello), an unguessable identity, and on tcp the CURVE keys of both sockets."""
        _check_endpoint(endpoint)
        self.connect_timeout = hang_timeout if connect_timeout is None else connect_timeout
        if not name or not isinstance(name, str) or name.endswith(HB_SUFFIX):
            raise ValueError(f"link name {name!r}: expected a non-empty string not ending in "
                             f"{HB_SUFFIX!r}")
        self.endpoint, self.name = endpoint, name
        self.heartbeat, self.hang_timeout, self.max_bytes = heartbeat, hang_timeout, max_bytes
        self.credentials = credentials
        self.token = credentials.token if credentials is not None else None
        self.identity = name if credentials is None else f"{name}~{secrets.token_hex(8)}"
        self._sock = self._socket()
        self._sock.setsockopt(zmq.IDENTITY, self.identity.encode())
        self._sock.setsockopt(zmq.MAXMSGSIZE, int(max_bytes))
        self._sock.setsockopt(zmq.LINGER, 0)
        self._sock.connect(endpoint)
        self._recv = _Receiver(self._sock)
        self._seq = 0
        self._closed = False
        self._stop = threading.Event()
        self._thread = None
        if heartbeat is not None:
            if not heartbeat > 0 or not hang_timeout > heartbeat:
                raise ValueError(f"heartbeat {heartbeat!r} s and hang_timeout {hang_timeout!r} "
                                 f"s: expected 0 < heartbeat < hang_timeout")
            self._thread = threading.Thread(target=self._watch, name=f"waveice-{name}-hb",
                                            daemon=True)
            self._thread.start()

    def _socket(self) -> zmq.Socket:
        """A DEALER, a CURVE client of the hub where the credentials carry keys."""
        sock = _context().socket(zmq.DEALER)
        c = self.credentials
        if c is not None and c.server_public:
            sock.curve_serverkey = c.server_public.encode()
            sock.curve_publickey = c.public.encode()
            sock.curve_secretkey = c.secret.encode()
        return sock

    def _watch(self) -> None:
        """Heartbeat thread: beat every ``heartbeat`` s, exit the process with code 3 when the
        hub has not answered for ``hang_timeout`` s."""
        sock = self._socket()
        sock.setsockopt(zmq.IDENTITY, (self.identity + HB_SUFFIX).encode())
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.SNDHWM, 4)
        sock.setsockopt(zmq.MAXMSGSIZE, 1 << 16)
        sock.connect(self.endpoint)
        beat = encode("heartbeat", 0)
        try:
            answered = next_beat = last = time.monotonic()
            # until the hub first answers, allow connect_timeout instead of hang_timeout
            limit = max(self.hang_timeout, self.connect_timeout)
            while not self._stop.is_set():
                now = time.monotonic()
                if now - last > _STALL_S:
                    # this process was stopped or starved (SIGSTOP, suspend): the hub had no
                    # chance to answer beats we did not send; judge it afresh from now
                    answered = next_beat = now
                last = now
                if now >= next_beat:
                    try:
                        sock.send_multipart(beat, flags=zmq.NOBLOCK)
                    except zmq.ZMQError:
                        pass  # queue full while the hub is away: the deadline decides
                    next_beat = now + self.heartbeat
                silent = now - answered
                if silent > limit:
                    _exit_process(f"waveice {self.name}: coordinator silent for {silent:.1f} s, "
                                  f"exiting\n")
                wait = min(next_beat - now, answered + limit - now, _SLICE_S)
                if sock.poll(_ms(max(wait, 0.0))):
                    while True:
                        try:
                            sock.recv_multipart(flags=zmq.NOBLOCK, copy=False)
                        except zmq.Again:
                            break
                    answered = time.monotonic()
                    limit = self.hang_timeout
        except zmq.ContextTerminated:
            pass  # this process is shutting ZeroMQ down: nothing left to watch
        except Exception as e:  # a dead watchdog would let the component outlive the hub
            if not self._stop.is_set():
                _exit_process(f"waveice {self.name}: heartbeat thread failed "
                              f"({type(e).__name__}: {e}), exiting\n")
        finally:
            sock.close(linger=0)

    def send(self, kind: str, t: int, body=None, arrays=None) -> list:
        """Send one message to the coordinator (zero-copy); returns its frames. Do not modify
        the arrays in place afterwards."""
        frames = encode(kind, t, body, arrays, seq=self._seq)
        _send_frames(self._sock, frames)
        self._seq += 1
        return frames

    def recv(self, timeout: float) -> Message:
        """Next message from the coordinator; ``TimeoutError`` after ``timeout`` seconds,
        ``ProtocolError`` for a malformed one."""
        frames = self._recv(timeout)
        if frames is None:
            raise TimeoutError(f"{self.name}: no message from the coordinator in {timeout:g} s")
        try:
            return decode(frames, max_bytes=self.max_bytes)
        except ProtocolError as e:
            raise ProtocolError(f"{self.name}: from the coordinator: {e}") from None

    def close(self, linger: float = 1.0) -> None:
        """Stop the watchdog thread, then close the socket, waiting at most ``linger`` s for
        messages still queued (so a last ``final`` leaves before the process exits)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._sock.close(linger=_ms(linger))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
