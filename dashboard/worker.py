"""The compute worker: one warm process that runs the numerics of every kernel of ``make app``.

    .venv/bin/python -m dashboard.worker --socket PATH [--parent PID] [--remove-dir]

It imports the numerical core once, builds the default scenario and runs the first render's
work on it (the default path's exposure and risk), so that numba's kernels, geopandas and the
scenario are in memory. Then it listens on the Unix socket ``PATH`` and *forks one child per
request* (:class:`dashboard.compute.WorkerCompute` makes one connection per operation): each
child starts from the warm state, shares its memory with the worker page by page until it
writes, runs one operation of :data:`dashboard.ops.OPS`, sends back progress, handed-over values
and the result, and exits. Children run side by side, as many as there are requests; the
kernels' own memory stays that of the widgets and the results.

* **Cancelling:** a ``("cancel",)`` message, or the kernel closing the connection, sets the
  child's cancel event, which the operation checks as it would in the kernel.
* **Who may connect:** the socket is made readable and writable by its owner only, and each
  peer's uid (``SO_PEERCRED``) must be the worker's; ``make app`` puts it in a private temporary
  directory. Requests are pickles, as between Jupyter and its kernels: only the user's own
  processes can send them.
* **Stopping:** SIGTERM or SIGINT, or the process ``--parent`` (Voila, in ``make app``) ending;
  the socket is removed (and, with ``--remove-dir``, its directory if empty).
* **Forking safely:** the worker itself never runs a request and starts no thread; it checks
  that it has only its main thread (and OpenBLAS's, which fork safely) before serving.
"""

from __future__ import annotations

import argparse
import logging
import os
import pickle
import select
import signal
import socket
import struct
import sys
import threading
import time

from .compute import ScenarioRef, recv, send

__all__ = ["Worker", "main"]

log = logging.getLogger("skyrisk.worker")

PROGRESS_INTERVAL = 0.1
"""Seconds between the progress messages a child sends (forced ones go at once)."""

_PEERCRED = struct.Struct("3i")


def _portable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling, else a RuntimeError with its type and message."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Worker:
    """The warm process and its listening socket (see the module's docstring).

    Parameters
    ----------
    address : str
        The Unix socket's path (its directory should be private to the user).
    parent : int, optional
        Stop when this process has ended.
    warm : bool
        Run the first render's work before serving (default True; tests may skip it).
    """

    def __init__(self, address: str, parent: int | None = None, warm: bool = True):
        self.address = str(address)
        self.parent = parent
        self.scenarios: dict = {}
        self._stop = False
        self._children: set[int] = set()
        if os.path.exists(self.address):
            raise FileExistsError(f"--socket {self.address!r} exists already: is another worker running?")
        # Listen first, so that kernels starting meanwhile connect and wait instead of failing.
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.bind(self.address)
        os.chmod(self.address, 0o600)
        self._inode = os.stat(self.address).st_ino
        self.sock.listen(256)
        self._warm_up(warm)

    def _warm_up(self, warm: bool) -> None:
        tic = time.perf_counter()
        from . import ops

        self.ops = ops
        scenario = ops.scenario(ops.Context())
        self.scenarios[scenario.name] = scenario
        if warm:
            from .compute import LocalCompute
            from .state import AppState

            # The first render's own work, as a kernel does it: the drawn path's exposure and risk.
            state = AppState(scenario, compute=LocalCompute())
            state.wait_risk(300)
            if state.risk_table is None:
                log.warning("skyrisk worker: the warm-up assessment failed: %s", state.risk_note)
            del state
        threads = [t.name for t in threading.enumerate() if t is not threading.main_thread()]
        if threads:
            raise RuntimeError(f"the worker must not fork with threads running; it has {threads}")
        log.info("skyrisk worker ready on %s in %.1f s (scenario %r)", self.address, time.perf_counter() - tic,
                 scenario.name)

    # --- serving ----------------------------------------------------------------------------
    def serve(self) -> None:
        """Accept and fork until stopped; then remove the socket."""
        signal.signal(signal.SIGTERM, self._on_signal)
        signal.signal(signal.SIGINT, self._on_signal)
        try:
            while not self._stop:
                self._reap()
                if self.parent is not None and not _alive(self.parent):
                    log.info("skyrisk worker: its parent %d has ended; stopping", self.parent)
                    break
                try:
                    ready = select.select([self.sock], [], [], 1.0)[0]
                except InterruptedError:
                    continue
                if ready:
                    self._accept()
        finally:
            self.close()

    def _on_signal(self, signum, frame) -> None:
        self._stop = True

    def _reap(self) -> None:
        for pid in list(self._children):
            try:
                done, _ = os.waitpid(pid, os.WNOHANG)
            except ChildProcessError:
                done = pid
            if done:
                self._children.discard(pid)

    def _accept(self) -> None:
        try:
            conn, _ = self.sock.accept()
        except OSError:
            return
        _, uid, _ = _PEERCRED.unpack(conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, _PEERCRED.size))
        if uid != os.getuid():
            log.warning("skyrisk worker: refused a connection from uid %d", uid)
            conn.close()
            return
        pid = os.fork()
        if pid == 0:  # the child: one request, then exit without running the parent's clean-up
            code = 1
            try:
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                signal.signal(signal.SIGINT, signal.SIG_DFL)
                self.sock.close()
                self._answer(conn)
                code = 0
            except BaseException:  # noqa: BLE001  (the child must reach os._exit)
                log.exception("skyrisk worker child failed")
            finally:
                os._exit(code)
        self._children.add(pid)
        conn.close()

    def _answer(self, conn: socket.socket) -> None:
        """Run the one request on ``conn`` (in the child)."""
        try:
            message = recv(conn)
        except (EOFError, OSError):
            return
        _, op, kwargs = message
        kwargs = {k: self._scenario(v.name) if isinstance(v, ScenarioRef) else v for k, v in kwargs.items()}
        cancel = threading.Event()
        sending = threading.Lock()  # the cover reports from its search threads

        def listen():
            while True:
                try:
                    if recv(conn)[0] == "cancel":
                        cancel.set()
                except (EOFError, OSError):
                    cancel.set()  # the kernel has gone: nobody wants the result
                    return

        def reply(*message) -> None:
            with sending:
                send(conn, message)

        last = [0.0]

        def report(fraction, text, force=False) -> bool:
            now = time.monotonic()
            if force or now - last[0] >= PROGRESS_INTERVAL:
                last[0] = now
                try:
                    reply("progress", fraction, text)
                except OSError:
                    cancel.set()
            return cancel.is_set()

        threading.Thread(target=listen, name="skyrisk-worker-listen", daemon=True).start()
        ctx = self.ops.Context(report=report, cancel=cancel, emit=lambda kind, value: reply("emit", kind, value))
        try:
            result = self.ops.OPS[op](ctx, **kwargs)
        except BaseException as exc:  # noqa: BLE001  (every error goes back to the kernel)
            if not isinstance(exc, (ValueError, MemoryError)) and type(exc).__name__ != "Cancelled":
                log.exception("skyrisk worker: %s failed", op)
            reply("error", _portable(exc))
            return
        reply("result", result)

    def _scenario(self, name: str):
        if name not in self.scenarios:
            self.scenarios[name] = self.ops.scenario(self.ops.Context(), name=name)
        return self.scenarios[name]

    def close(self) -> None:
        """Stop listening and remove the socket (children finish their requests)."""
        self.sock.close()
        try:
            if os.stat(self.address).st_ino == self._inode:  # not a newer worker's socket
                os.unlink(self.address)
        except FileNotFoundError:
            pass


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dashboard.worker", description=__doc__.splitlines()[0])
    parser.add_argument("--socket", required=True, help="path of the Unix socket to listen on (in a private directory)")
    parser.add_argument("--parent", type=int, default=None, help="stop when this process has ended")
    parser.add_argument("--remove-dir", action="store_true", help="remove the socket's directory too when stopping (if empty)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    try:
        worker = Worker(args.socket, parent=args.parent)
    except (OSError, RuntimeError) as exc:
        print(f"skyrisk worker: {exc}", file=sys.stderr)
        return 1
    try:
        worker.serve()
    finally:
        if args.remove_dir:
            try:
                os.rmdir(os.path.dirname(os.path.abspath(args.socket)))
            except OSError:
                pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
