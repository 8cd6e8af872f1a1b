"""A real Voila server and Debian's Chromium for the browser tests (never a downloaded browser)."""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run"]


def require_chromium() -> None:
    """Skip without Chromium on a developer's machine; under CI its absence is a failure."""
    if CHROMIUM.exists():
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI must have Debian's Chromium at {CHROMIUM} (.ci/run installs it with apt-get)")
    pytest.skip(f"{CHROMIUM} is absent: install Debian's chromium package to run the browser tests")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class VoilaServer:
    """``voila NOTEBOOK`` on a free loopback port, stopped on exit; its log is kept for failures."""

    def __init__(self, notebook: Path, log_path: Path, env: dict | None = None, extra_args: list[str] | None = None):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.log_path = log_path
        voila = Path(sys.executable).with_name("voila")
        cmd = [str(voila), str(notebook), "--no-browser", f"--port={self.port}", "--Voila.ip=127.0.0.1",
               "--show_tracebacks=False", "--strip_sources=True", *(extra_args or [])]
        self._log = open(log_path, "w")
        self.proc = subprocess.Popen(cmd, cwd=PROJECT, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=os.environ | (env or {}))

    def wait_ready(self, timeout: float = 120.0) -> float:
        """Seconds until the server answers (it renders the notebook per request)."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"voila exited with {self.proc.returncode}:\n{self.log()}")
            # Voila takes the next port if this one was taken meanwhile (another xdist worker's
            # server, say): believe what it says, never poll a port it does not hold.
            m = re.search(r"is running at:\s*(http://\S+/)", self.log())
            if not m:
                time.sleep(0.3)
                continue
            self.url = m.group(1)
            try:  # a static file: answering it does not start a kernel
                with urllib.request.urlopen(self.url + "voila/static/favicon.ico", timeout=2):
                    return time.monotonic() - t0
            except urllib.error.HTTPError:
                return time.monotonic() - t0  # the server answers, whatever it says about the file
            except OSError:
                time.sleep(0.3)
        raise RuntimeError(f"voila did not answer within {timeout} s:\n{self.log()}")

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")[-4000:]

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self._log.close()


class KernelTracebacks:
    """Python tracebacks the kernel sends the page, which Voila shows nowhere.

    An exception in a widget callback (an ``error`` message) or a ``log.exception`` (a stderr
    ``stream``) reaches the browser only over the kernel's websocket: the page's text and the
    server's log never show it. Attach before ``page.goto``; ``found`` holds the messages.
    """

    MARKERS = ('"msg_type": "error"', "Traceback (most recent call last)")

    def __init__(self, page):
        self.found: list[str] = []
        page.on("websocket", self._on_websocket)

    def _on_websocket(self, ws) -> None:
        ws.on("framereceived", self._on_frame)

    def _on_frame(self, payload) -> None:
        text = payload if isinstance(payload, str) else bytes(payload).decode("utf-8", "replace")
        if any(marker in text for marker in self.MARKERS):
            start = max(0, min((text.find(m) for m in self.MARKERS if m in text)) - 200)
            self.found.append(text[start:start + 3000])

    def report(self) -> str:
        return "\n---\n".join(self.found)


# --- the app exactly as ``make app`` serves it -------------------------------------------------

MAKEFILE = PROJECT / "Makefile"


def require_make() -> None:
    """Skip without GNU make on a developer's machine; under CI its absence is a failure."""
    if shutil.which("make") and MAKEFILE.exists():
        return
    if os.environ.get("CI") == "true":
        pytest.fail("CI must have make: the app's server is started by `make app`")
    pytest.skip("make is absent: the app's server is started by `make app`")


class MakeAppServer(VoilaServer):
    """``make app`` itself on a free loopback port, so a test serves what the Makefile serves.

    The Makefile holds the server's flags (preheated pool, xsrf, kernel culling); a test or a
    benchmark only overrides its documented variables (``PORT``, ``POOL``, ``CULL_IDLE``, ...).
    make never reinstalls here (``-o`` on the install stamp), and the venv is this interpreter's.
    ``stop`` ends make, Voila and its kernels: they run in a process group of their own.
    """

    def __init__(self, log_path: Path, env: dict | None = None, make_vars: dict | None = None):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.log_path = log_path
        venv = Path(sys.executable).parent.parent
        variables = {"VENV": str(venv), "HOST": "127.0.0.1", "PORT": str(self.port), **(make_vars or {})}
        cmd = ["make", "--no-print-directory", "-o", str(venv / ".installed"), "app",
               *(f"{k}={v}" for k, v in variables.items())]
        self._log = open(log_path, "w")
        self.proc = subprocess.Popen(cmd, cwd=PROJECT, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=os.environ | (env or {}), start_new_session=True)

    def wait_pool(self, timeout: float = 180.0) -> None:
        """Wait until Voila says the preheated pool is full (its kernel has run the notebook's start)."""
        t0 = time.monotonic()
        while "is filled with" not in self.log_path.read_text(errors="replace"):
            if self.proc.poll() is not None:
                raise RuntimeError(f"make app exited with {self.proc.returncode}:\n{self.log()}")
            if time.monotonic() - t0 > timeout:
                raise RuntimeError(f"the kernel pool was not filled within {timeout} s:\n{self.log()}")
            time.sleep(0.5)

    def full_log(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def kernel_alive(self, kernel_id: str) -> bool:
        """Whether the server still has this kernel (``GET /api/kernels/<id>``: Voila lists none)."""
        try:
            with urllib.request.urlopen(f"{self.url}api/kernels/{kernel_id}", timeout=10) as r:
                return r.status == 200
        except urllib.error.HTTPError as e:
            if e.code == 404:
                return False
            raise

    def kernel_processes(self) -> list:
        """The server's kernel processes (``psutil.Process``), pooled ones included."""
        import psutil

        try:
            children = psutil.Process(self.proc.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            return []
        out = []
        for child in children:
            try:
                if "ipykernel_launcher" in " ".join(child.cmdline()):
                    out.append(child)
            except psutil.Error:
                pass
        return out

    def stop(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGTERM)  # make, Voila and the kernels
            self.proc.wait(timeout=20)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # whatever is left of the group
        except ProcessLookupError:
            pass
        self.proc.wait()
        self._log.close()


def page_kernel_id(html_or_page) -> str:
    """The kernel id a served page talks to (from its page config), given its HTML or a Playwright page."""
    html = html_or_page if isinstance(html_or_page, str) else html_or_page.content()
    m = re.search(r'"kernelId":\s*"([0-9a-f-]{36})"', html)
    if not m:
        raise AssertionError("the page carries no kernelId")
    return m.group(1)
