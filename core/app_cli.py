"""``skyrisk app``: serve the dashboard with Voila, from the installed package.

The command checks its options, turns them into Voila's (:func:`voila_arguments`, the same set
``make app`` has always passed) and replaces itself with ``python -m skyrisk.dashboard.launch``,
which starts the shared compute worker and then Voila on the app notebook that ships inside the
package. Nothing here imports the dashboard or a widget library: the launcher is named, not
imported, so the numerics' layers stay free of them (pyproject.toml's import contracts).

Defaults (``make app`` passes its variables of the same names): ``--host 127.0.0.1 --port 8866
--pool 1 --fill-delay 10 --cull-idle 600 --cull-interval 60 --connect-timeout 40 --max-kernels
12``, with the compute worker. What each does is in docs/howto/serve-a-class.md.
"""

from __future__ import annotations

import argparse
import ipaddress
import logging
import math
import os
import sys

__all__ = ["LAUNCHER", "AppOptions", "add_app_parser", "launch_command", "server_environment", "voila_arguments"]

log = logging.getLogger("skyrisk")

LAUNCHER = "skyrisk.dashboard.launch"
"""The module ``skyrisk app`` runs (``python -m``): the compute worker, then Voila."""

IOPUB_TIMEOUT_S = 60
"""Seconds Voila waits for a cell's output once the cell has run (nbclient's default, 4 s, dropped
outputs when many pages start at once)."""


class AppOptions(argparse.Namespace):
    """The options of ``skyrisk app`` (an :class:`argparse.Namespace` with these attributes).

    Attributes
    ----------
    host : str
        Address Voila listens on.
    port : int
        TCP port, 1-65535.
    pool : int
        Preheated kernels that run the notebook before anyone asks (0: none).
    fill_delay : float
        Seconds after a visitor takes a pooled kernel before the pool is refilled [s].
    cull_idle : float
        A kernel that exchanged no message for this long is shut down [s] (0: never).
    cull_interval : float
        How often idle kernels are looked for [s] (> 0).
    connect_timeout : float
        A visitor's kernel that no page connected to is shut down after this long [s] (0: left
        to the idle culler).
    max_kernels : int
        Most visitors' kernels at once (the pool comes on top), at least 1.
    token : str or None
        None: no token; "": Voila generates one; else the token to ask for.
    voila_args : list of str
        Further options passed to Voila as they are.
    """


# argparse's errors name the option: "argument --port: must be a TCP port, 1-65535; got 0"
def _whole_number(minimum: int, maximum: int | None = None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number; got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            valid = f"at least {minimum}" if maximum is None else f"{minimum}-{maximum}"
            raise argparse.ArgumentTypeError(f"must be {valid}; got {value}")
        return value
    return parse


def _seconds(allow_zero: bool = True):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number of seconds; got {text!r}") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            valid = "at least 0" if allow_zero else "greater than 0"
            raise argparse.ArgumentTypeError(f"must be a finite number of seconds, {valid}; got {text!r}")
        return value
    return parse


def _host(text: str) -> str:
    if not text.strip() or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f"must be an address or host name without spaces; got {text!r}")
    return text


def _is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or a name) is this machine's loopback, reachable from it alone."""
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return host == "localhost"


def add_app_parser(subparsers) -> None:
    """Add ``skyrisk app`` to ``subparsers``."""
    p = subparsers.add_parser(
        "app", help="serve the dashboard with Voila (the compute worker, a preheated pool, culling, a cap)",
        description="Serve the skyrisk dashboard with Voila from the installed package, as make app does. "
                    "Options after -- go to Voila as they are (e.g. -- --Voila.base_url=/skyrisk/).")
    p.add_argument("--host", type=_host, default="127.0.0.1", metavar="ADDRESS",
                   help="address to listen on (default 127.0.0.1; 0.0.0.0: every interface, then use --token)")
    p.add_argument("--port", type=_whole_number(1, 65535), default=8866, metavar="N", help="TCP port (default 8866)")
    p.add_argument("--pool", type=_whole_number(0), default=1, metavar="N",
                   help="kernels started and run before anyone asks (default 1; 0: none)")
    p.add_argument("--fill-delay", type=_seconds(), default=10.0, metavar="S",
                   help="refill the pool this long after a visitor takes a kernel (default 10 s)")
    p.add_argument("--no-worker", dest="worker", action="store_false",
                   help="each kernel computes itself (default: one compute worker shared by every page)")
    p.add_argument("--cull-idle", type=_seconds(), default=600.0, metavar="S",
                   help="shut down a kernel that exchanged no message for this long (default 600 s; 0: never)")
    p.add_argument("--cull-interval", type=_seconds(allow_zero=False), default=60.0, metavar="S",
                   help="look for idle kernels this often (default 60 s)")
    p.add_argument("--connect-timeout", type=_seconds(), default=40.0, metavar="S",
                   help="shut down a visitor's kernel that no page connected to after this long (default 40 s; "
                        "0: left to --cull-idle)")
    p.add_argument("--max-kernels", type=_whole_number(1), default=12, metavar="N",
                   help="most visitors' kernels at once, the pool on top (default 12); the next visitor is told "
                        "the server is full (HTTP 503)")
    p.add_argument("--token", nargs="?", const="", default=None, metavar="SECRET",
                   help="ask visitors for a token: SECRET, or one Voila generates and logs when none is given")
    p.add_argument("--offline", action="store_true",
                   help="a blank base map, no tile requests (SKYRISK_OFFLINE=1 for the kernels)")
    p.add_argument("voila_args", nargs=argparse.REMAINDER, metavar="-- VOILA_OPTION",
                   help="further options for Voila, after --")
    p.set_defaults(run=_cmd_app)


def voila_arguments(options: AppOptions) -> list[str]:
    """Voila's options for ``options`` (without the notebook): the server ``make app`` has run.

    A pool of preheated kernels that wait for their visitor, tracebacks and sources kept from the
    page, idle and never-connected kernels culled, at most ``max_kernels`` visitors' kernels,
    60 s for a cell's output; then the token and ``voila_args``. A chosen token is not among them
    (``ps`` shows a command line to every user of the machine): :func:`server_environment` hands
    it to Voila in ``JUPYTER_TOKEN``, and ``--token`` here tells Voila to ask for it.
    """
    args = [
        "--no-browser", f"--port={options.port}", f"--Voila.ip={options.host}",
        "--show_tracebacks=False", "--strip_sources=True",
        "--preheat_kernel=True", f"--pool_size={options.pool}", f"--VoilaKernelManager.fill_delay={options.fill_delay:g}",
        "--Voila.tornado_settings=disable_check_xsrf=True",
        f"--MappingKernelManager.cull_idle_timeout={options.cull_idle:g}",
        f"--MappingKernelManager.cull_interval={options.cull_interval:g}",
        "--MappingKernelManager.cull_connected=True",
        f"--SkyriskKernelManager.max_kernels={options.max_kernels}",
        f"--SkyriskKernelManager.connect_timeout={options.connect_timeout:g}",
        f"--VoilaExecutor.iopub_timeout={IOPUB_TIMEOUT_S}",
    ]
    if options.token is not None:
        args.append("--token")
    extra = list(options.voila_args or ())
    return args + (extra[1:] if extra[:1] == ["--"] else extra)


def server_environment(options: AppOptions, environ: dict) -> dict:
    """The server's environment: ``environ`` with ``SKYRISK_OFFLINE`` for ``--offline`` and the
    token in ``JUPYTER_TOKEN`` (jupyter_server reads it there); ``--token`` alone drops any
    ``JUPYTER_TOKEN`` or ``JUPYTER_TOKEN_FILE`` so that Voila generates one, as documented."""
    env = dict(environ)
    if options.offline:
        env["SKYRISK_OFFLINE"] = "1"
    if options.token is not None:
        env.pop("JUPYTER_TOKEN", None)
        env.pop("JUPYTER_TOKEN_FILE", None)
        if options.token:
            env["JUPYTER_TOKEN"] = options.token
    return env


def launch_command(options: AppOptions) -> list[str]:
    """The launcher's command line: this Python, ``-m`` :data:`LAUNCHER`, then Voila's options."""
    return [sys.executable, "-m", LAUNCHER, *([] if options.worker else ["--no-worker"]), "--",
            *voila_arguments(options)]


def _cmd_app(args) -> int:
    extra = list(args.voila_args or ())
    if extra and extra[0] != "--":
        raise ValueError(f"options for Voila go after --; got {extra[0]!r} (skyrisk app --help lists its own)")
    env = server_environment(args, os.environ)
    asked = args.token is not None or any(a == "--token" or a.startswith("--token=") for a in extra)
    if not asked and not _is_loopback(args.host):
        log.warning("skyrisk app: warning: --host %s serves every visitor who can reach this machine, and no --token "
                    "is asked for: anyone with the URL can run the app's computations here", args.host)
    print(f"skyrisk dashboard: http://{args.host}:{args.port}/", flush=True)
    sys.stderr.flush()
    command = launch_command(args)
    os.execve(command[0], command, env)  # Voila takes this process: Ctrl-C and signals reach it
    return 0  # not reached
