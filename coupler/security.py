"""Who may take part in a run: role tokens, CURVE keys and the ZAP handler.

Every run has one secret token per role (``wave``, ``ice``); a component proves its role by
sending the token in its ``hello``, and the hub binds that role to the connection (and, with
CURVE, to the client key) that presented it: a second or earlier peer cannot take the role,
and only the bound connection's heartbeats count (``transport.Hub``).

On tcp, ZeroMQ CURVE (Curve25519 key exchange, encrypted and authenticated frames; RFC 26,
CurveZMQ) is on by default: the coordinator's socket is a CURVE server, and its ZAP handler
(``zmq.auth.thread.ThreadAuthenticator``, ZeroMQ RFC 27) admits only the client keys of the
run. Keys are made per run, or read from a key file made by ``waveice keygen``. A component
gets the server's public key, its own key pair and its token through a key file (``waveice
component --keyfile``) or the environment variable ``WAVEICE_CREDENTIALS`` (the coordinator's
own children), never on the command line where ``ps`` shows them. ipc needs no keys: its
socket lives in a directory only the user can enter (mode 0700).
"""
from __future__ import annotations

import hmac
import ipaddress
import json
import os
import secrets
import socket
from dataclasses import dataclass, field
from pathlib import Path

from .errors import ConfigError

ROLES = ("wave", "ice")
ENV = "WAVEICE_CREDENTIALS"


def _keypair() -> tuple[str, str]:
    import zmq

    public, secret = zmq.curve_keypair()
    return public.decode(), secret.decode()


@dataclass(frozen=True)
class Credentials:
    """What one component needs: its role, token, and on tcp the server's public key and its
    own key pair (z85 text)."""

    role: str
    token: str
    server_public: str | None = None
    public: str | None = None
    secret: str | None = None

    def to_json(self) -> str:
        return json.dumps({k: getattr(self, k) for k in
                           ("role", "token", "server_public", "public", "secret")})

    @classmethod
    def from_json(cls, text: str, source: str) -> Credentials:
        try:
            d = json.loads(text)
            return cls(d["role"], d["token"], d.get("server_public"), d.get("public"),
                       d.get("secret"))
        except (ValueError, KeyError, TypeError) as e:
            raise ConfigError(f"not a component key file ({type(e).__name__}: {e})",
                              file=source, expected="a file written by `waveice keygen` or "
                              "by the coordinator") from None

    @classmethod
    def find(cls, keyfile: str | None) -> Credentials | None:
        """From ``keyfile``, else from ``$WAVEICE_CREDENTIALS``, else None."""
        if keyfile:
            try:
                return cls.from_json(Path(keyfile).read_text(), keyfile)
            except OSError as e:
                raise ConfigError(f"cannot read the key file: {e.strerror}",
                                  file=keyfile) from None
        text = os.environ.get(ENV)
        return cls.from_json(text, f"${ENV}") if text else None


@dataclass
class RunKeys:
    """The coordinator's side: a token per role and, with ``curve``, the server key pair and
    each role's client key pair."""

    tokens: dict[str, str]
    server: tuple[str, str] | None = None  # (public, secret)
    clients: dict[str, tuple[str, str | None]] = field(default_factory=dict)

    @classmethod
    def generate(cls, curve: bool) -> RunKeys:
        tokens = {r: secrets.token_hex(16) for r in ROLES}
        if not curve:
            return cls(tokens)
        return cls(tokens, _keypair(), {r: _keypair() for r in ROLES})

    @classmethod
    def load(cls, path: str, key: str = "components.keyfile") -> RunKeys:
        """A coordinator key file (``waveice keygen``)."""
        try:
            d = json.loads(Path(path).read_text())
            return cls(dict(d["tokens"]), tuple(d["server"]),
                       {r: (pub, None) for r, pub in d["clients"].items()})
        except OSError as e:
            raise ConfigError(f"cannot read the key file {path}: {e.strerror}",
                              key=key) from None
        except (ValueError, KeyError, TypeError) as e:
            raise ConfigError(f"{path} is not a coordinator key file ({e})", key=key,
                              expected="a coordinator.key written by `waveice keygen`") from None

    @property
    def curve(self) -> bool:
        return self.server is not None

    def credentials(self, role: str) -> Credentials:
        pub, sec = self.clients.get(role, (None, None))
        return Credentials(role, self.tokens[role], self.server[0] if self.server else None,
                           pub, sec)

    def role_of_key(self, z85: str) -> str | None:
        for r, (pub, _) in self.clients.items():
            if pub == z85:
                return r
        return None

    def check_token(self, role, token) -> bool:
        want = self.tokens.get(role) if isinstance(role, str) else None
        return want is not None and isinstance(token, str) and \
            hmac.compare_digest(want.encode(), token.encode())


def write_private(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` readable by the user only (mode 0600)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text + "\n")
    os.chmod(path, 0o600)


def keygen(directory: str | Path) -> list[Path]:
    """``waveice keygen DIR``: coordinator.key (server key pair, the clients' public keys, the
    role tokens) and wave.key, ice.key (each component's credentials), all mode 0600."""
    d = Path(directory)
    keys = RunKeys.generate(curve=True)
    out = [d / "coordinator.key"]
    write_private(out[0], json.dumps({"server": list(keys.server), "tokens": keys.tokens,
                                      "clients": {r: p for r, (p, _) in keys.clients.items()}}))
    for r in ROLES:
        out.append(d / f"{r}.key")
        write_private(out[-1], keys.credentials(r).to_json())
    return out


def is_loopback(address: str) -> bool:
    """True if ``address`` (a host name or IP) only reaches this machine."""
    if address in ("localhost",):
        return True
    try:
        return ipaddress.ip_address(address).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(address, None)
    except OSError:
        return False
    return bool(infos) and all(ipaddress.ip_address(i[4][0]).is_loopback for i in infos)


class Authenticator:
    """The ZAP handler of a CURVE hub: admits the client keys of ``keys`` only, counts the
    refused ones (``denied``) and logs each refused key once through ``log``."""

    DOMAIN = "waveice"

    def __init__(self, context, keys: RunKeys, log=None):
        from zmq.auth.thread import ThreadAuthenticator

        self.keys = keys
        self.log = log
        self.denied = 0
        self._seen: set = set()
        self._auth = self._start(ThreadAuthenticator, context)
        self._auth.configure_curve_callback(self.DOMAIN, credentials_provider=self)

    @staticmethod
    def _start(factory, context, wait: float = 2.0):
        """A started ZAP handler. The context has one ZAP endpoint, and the previous hub's
        handler releases it only when the context's reaper has closed its socket (or, for a
        hub never closed, when it is collected): binding meanwhile fails with EADDRINUSE, so
        the bind is retried for up to ``wait`` s."""
        import gc
        import time

        import zmq

        end = time.monotonic() + wait
        while True:
            auth = factory(context)
            try:
                auth.start()
                return auth
            except zmq.ZMQError as exc:
                if auth.zap_socket is not None:
                    auth.zap_socket.close(linger=0)
                    auth.zap_socket = None
                if exc.errno != zmq.EADDRINUSE or time.monotonic() > end:
                    raise
                gc.collect()
                time.sleep(0.05)

    def callback(self, domain: str, key: bytes) -> bool:
        z85 = key.decode() if isinstance(key, bytes) else str(key)
        if self.keys.role_of_key(z85) is not None:
            return True
        self.denied += 1
        if z85 not in self._seen and self.log is not None:
            self._seen.add(z85)
            self.log(f"waveice: refused a connection with an unknown CURVE key {z85[:8]}...")
        return False

    def stop(self) -> None:
        self._auth.stop()
