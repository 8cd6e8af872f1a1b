"""``skyrisk app``'s launcher: the shared compute worker, then Voila on the packaged app notebook.

    python -m skyrisk.dashboard.launch [--no-worker] -- VOILA_OPTIONS...

``skyrisk app`` (:mod:`skyrisk.app_cli`) builds Voila's options and runs this module by name, so
that the command line imports nothing of the dashboard. Here:

1. the app notebook, package data of :mod:`skyrisk.dashboard` (``app.ipynb``, found through
   :mod:`importlib.resources`, so it works from a wheel as from a checkout), is copied into a
   private temporary folder: Voila starts kernels in the notebook's folder, and a kernel started
   inside the package's folder would import its modules (``state``, ``jobs``, ...) under their
   bare names;
2. unless ``--no-worker``, the compute worker (:mod:`skyrisk.dashboard.worker`) is started on a
   Unix socket in a private folder, told to stop when this process ends (``--parent``) and to
   remove that folder, and its socket is put into ``SKYRISK_WORKER`` for the kernels;
3. Voila runs in this process (:func:`skyrisk.dashboard.serve.main`), with the options given.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.resources
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["APP_NOTEBOOK", "copy_app_notebook", "main", "start_worker"]

APP_NOTEBOOK = "app.ipynb"
"""The app notebook's name among :mod:`skyrisk.dashboard`'s package data."""

WORKER_ENV = "SKYRISK_WORKER"
"""Environment variable the kernels read the compute worker's socket from."""


def copy_app_notebook(folder: str | os.PathLike) -> Path:
    """Write the packaged app notebook into ``folder`` (which must exist); its path there."""
    target = Path(folder) / APP_NOTEBOOK
    source = importlib.resources.files("skyrisk.dashboard").joinpath(APP_NOTEBOOK)
    target.write_bytes(source.read_bytes())
    return target


def start_worker() -> tuple[subprocess.Popen, str]:
    """Start the compute worker on a socket in a new private folder; the process and the socket's path.

    The worker stops when this process ends and removes the folder (``--parent``, ``--remove-dir``);
    it does not get the server's token (``JUPYTER_TOKEN``, ``JUPYTER_TOKEN_FILE``)."""
    folder = tempfile.mkdtemp(prefix="skyrisk-")
    socket = os.path.join(folder, "worker.sock")
    env = {k: v for k, v in os.environ.items() if k not in ("JUPYTER_TOKEN", "JUPYTER_TOKEN_FILE")}
    proc = subprocess.Popen([sys.executable, "-m", "skyrisk.dashboard.worker", "--socket", socket,
                             "--parent", str(os.getpid()), "--remove-dir"], env=env)
    return proc, socket


def main(argv: list[str] | None = None) -> int:
    """Run the launcher (see the module's docstring); returns when Voila stops."""
    parser = argparse.ArgumentParser(prog=f"python -m {__spec__.name if __spec__ else 'skyrisk.dashboard.launch'}",
                                     description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--no-worker", dest="worker", action="store_false",
                        help="no shared compute worker: each kernel computes itself")
    parser.add_argument("voila_args", nargs=argparse.REMAINDER, help="after --: Voila's options")
    args = parser.parse_args(argv)
    voila_args = args.voila_args[1:] if args.voila_args[:1] == ["--"] else args.voila_args

    from skyrisk.dashboard.serve import main as serve

    with contextlib.ExitStack() as stack:
        folder = tempfile.mkdtemp(prefix="skyrisk-app-")
        stack.callback(shutil.rmtree, folder, ignore_errors=True)
        notebook = copy_app_notebook(folder)
        if args.worker:
            worker, socket = start_worker()
            os.environ[WORKER_ENV] = socket
            # the worker removes its folder itself; this covers a worker that died before it could
            stack.callback(shutil.rmtree, os.path.dirname(socket), ignore_errors=True)
            stack.callback(_stop, worker)
        serve([str(notebook), *voila_args])
    return 0


def _stop(proc: subprocess.Popen) -> None:
    """Stop the worker now rather than when it next notices this process is gone."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


if __name__ == "__main__":
    sys.exit(main())
