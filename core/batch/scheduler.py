"""Connect to a Dask scheduler, and fail fast on an address where none is.

:func:`connect_scheduler` first probes the address itself, within a few seconds: a TCP
connection (refused, or no answer: nothing listens there), then the scheduler's greeting. A Dask
scheduler speaks first on a new connection, with its handshake: one message framed as
``distributed.comm.tcp`` frames them (a little-endian uint64 length, the frame count, each
frame's length, then msgpack holding ``compression``, ``python`` and ``pickle-protocol``). A
server that says anything else (sshd's ``SSH-2.0-…`` banner, which ``distributed`` would read
as a message of 2.82 EiB) or nothing at all (an HTTP server waiting for its request) is not a
scheduler. The probe then hands the scheduler its own handshake back, so the scheduler sees a
proper, closed connection rather than a failed one, and only then is
``distributed.Client`` made, with the rest of the time budget.
"""

from __future__ import annotations

import socket
import struct
import time

__all__ = ["connect_scheduler", "probe_scheduler", "SCHEDULER_TIMEOUT"]

SCHEDULER_TIMEOUT = 10.0
"""Longest wait for ``--scheduler`` to answer as a Dask scheduler [s]."""

_CONNECT = 3.0  # [s] for the TCP connection
_GREETING = 3.0  # [s] for the scheduler's handshake, once connected
_MAX_HANDSHAKE = 1 << 16  # [bytes]; a handshake is about 60


def _recv_exactly(sock: socket.socket, n: int, deadline: float) -> bytes:
    data = b""
    while len(data) < n:
        sock.settimeout(max(deadline - time.monotonic(), 0.001))
        chunk = sock.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data


def _more(sock: socket.socket) -> bytes:
    """What else a server has sent already (up to 48 bytes, waiting 0.2 s at most), to show it."""
    try:
        sock.settimeout(0.2)
        return sock.recv(48)
    except OSError:
        return b""


def _shown(data: bytes) -> str:
    """The first bytes a server sent, printable (control characters escaped)."""
    return repr(data[:40])[1:] + ("…" if len(data) > 40 else "")


def probe_scheduler(address: str, *, connect_timeout: float = _CONNECT, greeting_timeout: float = _GREETING,
                    name: str = "scheduler") -> None:
    """Check that a Dask scheduler answers at ``address``, without ``distributed``'s own reads.

    Parameters
    ----------
    address : str
        ``tcp://host:port``, ``host:port`` or ``tls://host:port`` (TLS: only the connection is
        probed; the greeting is encrypted). Other schemes are not probed.
    connect_timeout, greeting_timeout : float
        Longest wait for the TCP connection, then for the scheduler's handshake [s].
    name : str
        How messages name the address's argument (``--scheduler`` on the command line).

    Raises
    ------
    ValueError
        "nothing listens at ADDRESS (…)" when the connection is refused, unanswered or the host
        is unknown; "ADDRESS is not a Dask scheduler (…)" when the server greets otherwise or not
        at all.
    """
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(address)
        host, port = parse_host_port(location) if scheme in ("tcp", "tls") else (None, None)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} {address!r} is not an address like tcp://host:8786 ({exc})") from None
    if host is None:
        return
    try:
        sock = socket.create_connection((host, int(port)), timeout=connect_timeout)
    except socket.gaierror as exc:
        raise ValueError(f"{name}: nothing listens at {address} (host {host!r} is not known: {exc.strerror})") from None
    except ConnectionRefusedError:
        raise ValueError(f"{name}: nothing listens at {address} (connection refused)") from None
    except (TimeoutError, socket.timeout):
        raise ValueError(f"{name}: nothing listens at {address} (no answer within {connect_timeout:g} s)") from None
    except OSError as exc:
        raise ValueError(f"{name}: nothing listens at {address} ({exc.strerror or exc})") from None
    with sock:
        if scheme == "tls":
            return
        not_dask = f"{name} {address} is not a Dask scheduler"
        deadline = time.monotonic() + greeting_timeout
        try:
            head = _recv_exactly(sock, 16, deadline)
        except (TimeoutError, socket.timeout):
            raise ValueError(f"{not_dask} (it sent no handshake within {greeting_timeout:g} s; a scheduler sends "
                             f"one at once, an HTTP server waits for a request)") from None
        except OSError as exc:
            raise ValueError(f"{not_dask} (the connection failed: {exc.strerror or exc})") from None
        if len(head) < 16:
            told = f"; it sent {_shown(head)}" if head else ""
            raise ValueError(f"{not_dask} (it closed the connection without a handshake{told})")
        total, frames = struct.unpack("<QQ", head)
        if not (16 <= total <= _MAX_HANDSHAKE and 1 <= frames <= 16 and total >= 8 + 8 * frames):
            raise ValueError(f"{not_dask} (it greeted with {_shown(head + _more(sock))}, not a Dask handshake)")
        try:
            rest = _recv_exactly(sock, total - 8, deadline)
        except (TimeoutError, socket.timeout, OSError):
            rest = b""
        # rest: each frame's length, then the frames
        lengths = struct.unpack(f"<{frames}Q", rest[:8 * frames]) if len(rest) >= 8 * frames else (-1,)
        payload = rest[8 * frames:]
        if len(rest) != total - 8 or sum(lengths) != len(payload) or b"pickle-protocol" not in payload:
            raise ValueError(f"{not_dask} (it greeted with {_shown(head + rest)}, not a Dask handshake)")
        try:  # its own handshake back: the scheduler logs no failed connection
            sock.sendall(head + rest)
        except OSError:
            pass


def connect_scheduler(address: str, timeout: float = SCHEDULER_TIMEOUT, name: str = "scheduler"):
    """A ``distributed.Client`` of the scheduler at ``address``, or a one-line ValueError within
    about ``timeout`` seconds [s] (:func:`probe_scheduler`, then the client's own connection)."""
    from distributed import Client

    t0 = time.monotonic()
    budget = max(float(timeout), 3.0)
    probe_scheduler(address, connect_timeout=min(_CONNECT, budget / 3), greeting_timeout=min(_GREETING, budget / 3),
                    name=name)
    left = max(budget - (time.monotonic() - t0), 1.0)
    try:
        return Client(address, timeout=left)
    except Exception as exc:  # noqa: BLE001 - whatever distributed raises, the user gets one line
        message = " ".join(str(exc).split()) or type(exc).__name__
        raise ValueError(f"{name} {address} is not a Dask scheduler that answers within {budget:g} s "
                         f"({type(exc).__name__}: {message})") from None
