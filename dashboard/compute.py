"""Where the dashboard's numerics run: in the kernel itself, or in one compute worker shared by every kernel.

The panel's state and jobs never call the numerical core directly: they ask a *compute* to run
an operation of :mod:`skyrisk.dashboard.ops` (the drawn path's exposure, the Pareto search, the risk
assessment, the replanning) by name, with keyword arguments, and get its result back.

* :class:`LocalCompute` runs it in this process (JupyterLab, tests, the command line's panel):
  the kernel then imports numba, scipy, pandas' and geopandas' stack on first use.
* :class:`WorkerCompute` sends it to a :mod:`skyrisk.dashboard.worker` process over a Unix socket. The
  worker has imported and warmed everything once; it forks one child per request, so every
  request starts from the warm state and many kernels' requests run side by side. A kernel of
  ``make app`` then holds only the widgets, the scenario's data and the results (about half the
  memory of one that computes itself: docs/howto/serve-a-class.md).

:func:`default_compute` chooses: the worker named by the ``SKYRISK_WORKER`` variable (the socket's
path, which ``make app`` sets), else the kernel itself.

The wire protocol is this module's own: length-prefixed pickles (:func:`send`, :func:`recv`).
Only processes of the same user can connect (the socket lives in a private directory, and the
worker checks the peer's uid), as for Jupyter's own kernels.

This module imports no numerical library: a kernel that computes in a worker never loads them.
"""

from __future__ import annotations

import logging
import os
import pickle
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass

__all__ = [
    "WORKER_VARIABLE",
    "CONNECT_TIMEOUT",
    "QUICK_OPS",
    "ScenarioRef",
    "WorkerGone",
    "LocalCompute",
    "WorkerCompute",
    "default_compute",
    "send",
    "recv",
]

log = logging.getLogger(__name__)

WORKER_VARIABLE = "SKYRISK_WORKER"
"""The environment variable naming the compute worker's socket (``make app`` sets it)."""

CONNECT_TIMEOUT = 120.0
"""Seconds a kernel waits for the worker's socket to appear (the worker starts with Voila and
warms up for a few seconds; pooled kernels start at the same time)."""

QUICK_OPS = frozenset({"exposure", "totals"})
"""Operations the kernel asks on its main thread while the user edits: one shared connection."""

_HEADER = struct.Struct("!Q")


def send(sock: socket.socket, message) -> None:
    """Send one message: its pickle's length (8 bytes, big-endian), then the pickle."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    sock.sendall(_HEADER.pack(len(data)) + data)


def _exactly(sock: socket.socket, n: int) -> bytes:
    chunks, left = [], n
    while left:
        chunk = sock.recv(min(left, 1 << 20))
        if not chunk:
            raise EOFError("the connection closed")
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def recv(sock: socket.socket):
    """Receive one message sent by :func:`send` (EOFError when the other side has closed)."""
    (n,) = _HEADER.unpack(_exactly(sock, _HEADER.size))
    return pickle.loads(_exactly(sock, n))


@dataclass(frozen=True)
class ScenarioRef:
    """A scenario the worker holds, sent by name instead of by value (its grid and layers are MBs)."""

    name: str


class WorkerGone(RuntimeError):
    """The compute worker could not be reached, or stopped during a request."""


def _ask_to_stop(sock) -> bool:
    try:
        send(sock, ("cancel",))
    except OSError:  # the child has finished meanwhile: its result (or EOF) follows
        pass
    return True


class LocalCompute:
    """Runs the operations of :mod:`skyrisk.dashboard.ops` in this process.

    Attributes
    ----------
    graphs : skyrisk.dashboard.graphs.GraphCache
        G_σ of the last frontier search, reused by the next one with the same scenario, σ and
        weight (another r through ``Graph.with_r``).
    """

    remote = False

    def __init__(self):
        from .graphs import GraphCache

        self.graphs = GraphCache()

    def scenario(self, name: str | None = None):
        """The scenario ``name`` of :func:`skyrisk.scenarios.registry.get_scenario` (default: the default one)."""
        from . import ops

        return ops.scenario(ops.Context(), name=name)

    def run(self, op: str, kwargs: dict, *, report=None, cancel=None, emit=None):
        """Run ``op`` with ``kwargs``: what :data:`skyrisk.dashboard.ops.OPS` ``[op]`` returns, or what it raises.

        ``report(fraction, text, force=False)`` receives progress and returns True to stop;
        ``cancel`` (an Event) stops the work once set; ``emit(kind, value)`` receives what the
        operation hands over before it ends (the frontier before its route table).
        """
        from . import ops

        ctx = ops.Context(report=report, cancel=cancel, emit=emit, graphs=self.graphs)
        return ops.OPS[op](ctx, **kwargs)

    def forget(self) -> None:
        """Drop cached graphs (the scenario changed)."""
        self.graphs.clear()

    def close(self) -> None:
        """Nothing to close: the work runs in this process."""


class WorkerCompute:
    """Runs the operations of :mod:`skyrisk.dashboard.ops` in the :mod:`skyrisk.dashboard.worker` at ``address``.

    A run sends the request, then receives progress, handed-over values and the result (or the
    exception, raised here as it was raised there), over a connection of its own or, for the
    quick operations, over the kernel's one shared connection. Setting ``cancel``, a
    ``report`` that returns True, or an exception in ``emit`` stops the worker's child (it
    stops at its next check, as the same work in the kernel would).

    Parameters
    ----------
    address : str
        The worker's socket path.
    connect_timeout : float
        Seconds the first connection waits for the socket to appear (default :data:`CONNECT_TIMEOUT`);
        once the worker has answered, a failed connection raises :class:`WorkerGone` at once.
    """

    remote = True

    def __init__(self, address: str, connect_timeout: float = CONNECT_TIMEOUT):
        self.address = str(address)
        self.connect_timeout = float(connect_timeout)
        self._refs: dict[int, tuple[object, str]] = {}
        self._lock = threading.Lock()
        self._reached = False
        self._session: socket.socket | None = None  # the quick operations' connection
        self._session_lock = threading.Lock()

    def _connect(self) -> socket.socket:
        # Only the first connection waits for the worker to start: once it has answered, a
        # missing socket means it has stopped, and the panel should say so at once.
        end = time.monotonic() + (0.0 if self._reached else self.connect_timeout)
        while True:
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                sock.connect(self.address)
                self._reached = True
                return sock
            except (FileNotFoundError, ConnectionRefusedError) as exc:
                sock.close()
                if time.monotonic() >= end:
                    raise WorkerGone(f"the compute worker at {self.address} is not running ({exc.strerror}); "
                                     "restart the app (make app)") from None
                time.sleep(0.1)

    def scenario(self, name: str | None = None):
        """The worker's scenario ``name`` (default: the default one), remembered so that requests
        name it instead of sending it."""
        value = self.run("scenario", {"name": name})
        with self._lock:
            self._refs[id(value)] = (value, value.name)
        return value

    def _outgoing(self, kwargs: dict) -> dict:
        with self._lock:
            refs = dict(self._refs)
        out = {}
        for key, value in kwargs.items():
            known = refs.get(id(value))
            out[key] = ScenarioRef(known[1]) if known is not None and known[0] is value else value
        return out

    def run(self, op: str, kwargs: dict, *, report=None, cancel=None, emit=None):
        """As :meth:`LocalCompute.run`, in the worker; :class:`WorkerGone` if it cannot be reached or stops.

        The quick operations (:data:`QUICK_OPS`, asked on the kernel's main thread as the user
        edits) share one connection, so one child serves them all; every other run has a
        connection, and a child, of its own.
        """
        if op in QUICK_OPS and report is None and cancel is None and emit is None:
            outcome = self._quick(op, kwargs)
        else:
            sock = self._connect()
            try:
                outcome = self._exchange(sock, op, kwargs, report, cancel, emit)
            finally:
                sock.close()
        kind, value = outcome
        if kind == "error":
            raise value
        return value

    def _quick(self, op: str, kwargs: dict):
        with self._session_lock:
            for attempt in (0, 1):
                if self._session is None:
                    self._session = self._connect()
                try:
                    return self._exchange(self._session, op, kwargs, None, None, None)
                except BaseException as exc:
                    # Whatever broke the exchange, the connection may hold half an answer: drop it.
                    self._session.close()
                    self._session = None
                    if not isinstance(exc, WorkerGone) or attempt:  # a fresh connection failed too
                        raise

    def _exchange(self, sock, op: str, kwargs: dict, report, cancel, emit) -> tuple[str, object]:
        """One request on ``sock``: ("result", value) or ("error", the exception the worker raised);
        a broken connection raises :class:`WorkerGone`."""
        try:
            send(sock, ("run", op, self._outgoing(kwargs)))
        except OSError as exc:
            raise WorkerGone(f"the compute worker stopped before {op!r} ({exc})") from None
        stopping = False
        while True:
            if not stopping and cancel is not None and cancel.is_set():
                stopping = _ask_to_stop(sock)
            if not select.select([sock], [], [], 0.05)[0]:
                continue
            try:
                message = recv(sock)
            except (EOFError, ConnectionError) as exc:
                raise WorkerGone(f"the compute worker stopped during {op!r} ({exc})") from None
            kind = message[0]
            if kind == "progress":
                if report is not None and report(*message[1:]) and not stopping:
                    stopping = _ask_to_stop(sock)
            elif kind == "emit":
                if emit is not None:
                    emit(message[1], message[2])
            elif kind in ("result", "error"):
                return kind, message[1]
            else:
                raise WorkerGone(f"the compute worker sent an unknown message {kind!r}")

    def forget(self) -> None:
        """Nothing to drop: the worker's children build what they need per request."""

    def close(self) -> None:
        """Close the quick operations' connection, which ends its child in the worker (a later quick
        call opens another). A kernel that ends closes it too: its child then ends as well."""
        with self._session_lock:
            if self._session is not None:
                self._session.close()
                self._session = None


def default_compute():
    """:class:`WorkerCompute` at ``$SKYRISK_WORKER`` when it is set (``make app``), else :class:`LocalCompute`."""
    address = os.environ.get(WORKER_VARIABLE, "").strip()
    return WorkerCompute(address) if address else LocalCompute()
