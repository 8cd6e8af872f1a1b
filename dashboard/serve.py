"""The app's server: Voila, whose kernels a page nobody opens does not keep, and at most so many.

``skyrisk app`` (and ``make app``) runs it through :mod:`skyrisk.dashboard.launch`, as
``python -m skyrisk.dashboard.serve app.ipynb ...`` with Voila's own options.
Two things differ from the plain ``voila`` command:

* **A page that never connects.** Voila gives every ``GET /`` a kernel, and a link preview or a
  ``curl`` holds it until the idle culler comes (``CULL_IDLE``, 600 s): four requests held four
  kernels, 721 MiB. :class:`SkyriskKernelManager` shuts down a visitor's kernel that no page has
  opened a websocket to once it has exchanged no message for ``connect_timeout`` seconds
  (checked every ``connect_check_interval``), i.e. that long after its page was rendered. A
  browser fetches the page's scripts and styles at once, but under load its scripts may take
  longer than that to connect (10 pages opened at once on 2 cores: none within 40 s); so a
  kernel whose client (address and User-Agent) has fetched one of Voila's assets since asking
  for the page gets ``browser_connect_timeout`` instead. Once a page has connected, the idle
  culler's rules apply. Pooled (preheated) kernels are never touched: nobody has asked for them.
* **A page that has gone.** A browser that closes its page sends Voila a beacon to shut the
  kernel down, but a phone that drops the page, a crashed or killed browser, or a beacon lost
  as the tab closes send nothing, and the kernel (and its child in the compute worker, which
  ends with the kernel's connection) stayed until the idle culler came, 7 to 12 minutes later.
  So a visitor's kernel whose last page websocket has closed is shut down once no page has
  reconnected for ``disconnect_timeout`` seconds (a reload or a network blip reconnects well
  within it).
* **A cap.** At most ``max_kernels`` visitors' kernels (the preheated pool comes on top): a
  visitor beyond it gets a short page, "the server is full, try again in a minute" (HTTP 503
  with ``Retry-After``), that reloads itself, instead of a kernel.

Both are traitlets of :class:`SkyriskKernelManager` (``--SkyriskKernelManager.max_kernels=8``),
which Voila's pool wraps as it wraps any ``VoilaConfiguration.multi_kernel_manager_class``.
"""

from __future__ import annotations

import os
import re
import time
import uuid
from datetime import datetime, timedelta, timezone

from jupyter_server.services.kernels.kernelmanager import AsyncMappingKernelManager
from jupyter_server.utils import ensure_async
from tornado import web
from tornado.ioloop import PeriodicCallback
from traitlets import Float, Integer
from voila.app import Voila
from voila.tornado.handler import TornadoVoilaHandler

__all__ = ["FULL_PAGE", "RETRY_AFTER", "CappedVoilaHandler", "ServerFull", "SkyriskKernelManager", "SkyriskVoila",
           "main"]

RETRY_AFTER = 60
"""Seconds a refused visitor is asked to wait (the ``Retry-After`` header, and the page's reload)."""

FULL_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="refresh" content="{retry}">
<title>skyrisk: the server is full</title>
<style>
body {{ font-family: system-ui, sans-serif; max-width: 36em; margin: 4em auto; padding: 0 1em; color: #0b3d5c; }}
h1 {{ font-size: 1.4em; }}
</style></head>
<body class="skyrisk-server-full">
<h1>The server is full, try again in a minute</h1>
<p>Every seat of the skyrisk dashboard is taken just now ({kernels} open pages). A seat frees up
as soon as someone closes their page. This page tries again by itself in {retry} seconds.</p>
</body></html>
"""
"""The page a visitor beyond the cap gets (``str.format`` with ``kernels`` and ``retry``)."""


class ServerFull(web.HTTPError):
    """No kernel for a new visitor: the server holds ``max_kernels`` visitors' kernels already."""

    def __init__(self, kernels: int):
        super().__init__(503, reason="Server Full")
        self.kernels = kernels


def _preheated(kwargs: dict) -> bool:
    """Whether a start_kernel call is Voila's pool filling itself (its kernels' environment says so)."""
    return (kwargs.get("env") or {}).get("VOILA_PREHEAT") == "True"


class SkyriskKernelManager(AsyncMappingKernelManager):
    """Voila's kernels, minus those of pages that never connect, and at most ``max_kernels``."""

    max_kernels = Integer(12, min=1, config=True, help="""Most visitors' kernels at once (the preheated
        pool comes on top); a visitor beyond it gets the 'server is full' page (HTTP 503). About
        180 MiB each with make app's compute worker, 400 MiB without.""")

    connect_timeout = Float(40.0, min=0.0, config=True, help="""A visitor's kernel that no page has
        connected to is shut down once it has exchanged no message for this long [s] (its page's
        HTML was sent then); 0 leaves it to the idle culler.""")

    browser_connect_timeout = Float(300.0, min=0.0, config=True, help="""As ``connect_timeout``, for a
        kernel whose client has fetched the page's assets (a browser, whose scripts may be slow to
        connect under load) [s].""")

    connect_check_interval = Float(5.0, min=0.1, config=True, help="""How often kernels that no page
        has connected to, or whose pages have gone, are looked for [s].""")

    disconnect_timeout = Float(30.0, min=0.0, config=True, help="""A visitor's kernel whose pages have
        all closed their websockets is shut down once none has reconnected for this long [s]
        (a reload or a brief network loss reconnects within a few seconds); 0 leaves it to the
        idle culler.""")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._ever_connected: set[str] = set()
        self._preheating: set[str] = set()  # pool kernels being started: not yet in a pool's list
        self._visitor_starts = 0  # visitors' kernels being started: not yet counted in self._kernels
        self._connect_checker: PeriodicCallback | None = None
        self._page_client: dict[str, tuple[tuple, float]] = {}  # kernel → (client, time its page was asked)
        self._asset_seen: dict[tuple, float] = {}  # client → last time it fetched one of Voila's assets
        self._disconnected: dict[str, float] = {}  # kernel → when its last page websocket closed

    # --- who holds a kernel --------------------------------------------------------------

    def pooled_kernel_ids(self) -> set[str]:
        """Kernels of Voila's preheated pool that no visitor has taken yet."""
        pooled = set(self._preheating)
        for pool in getattr(self, "_pools", {}).values():  # Voila's pool (VoilaKernelManager) keeps them
            for task in pool:
                if task.done() and not task.cancelled() and task.exception() is None:
                    pooled.add(task.result().get("kernel_id"))
        return pooled

    def visitor_kernel_ids(self) -> list[str]:
        """Kernels given to a page (every kernel the server holds but the pooled ones)."""
        pooled = self.pooled_kernel_ids()
        return [k for k in self.list_kernel_ids() if k not in pooled]

    def visitor_kernels(self) -> int:
        """Visitors' kernels held or being started."""
        return len(self.visitor_kernel_ids()) + self._visitor_starts

    def is_full(self) -> bool:
        """Whether a new visitor would exceed ``max_kernels``."""
        return self.visitor_kernels() >= self.max_kernels

    # --- the kernel manager's own calls ------------------------------------------------------

    async def start_kernel(self, *args, **kwargs):
        self._start_connect_checker()
        if _preheated(kwargs):
            # Name the kernel first, so it counts as pooled from the moment it exists.
            kernel_id = kwargs.pop("kernel_id", None) or str(uuid.uuid4())
            self._preheating.add(kernel_id)
            try:
                return await super().start_kernel(*args, kernel_id=kernel_id, **kwargs)
            finally:
                self._preheating.discard(kernel_id)
        if self.is_full():  # a page without a pooled kernel: the cap holds here too
            raise ServerFull(self.visitor_kernels())
        self._visitor_starts += 1
        try:
            return await super().start_kernel(*args, **kwargs)
        finally:
            self._visitor_starts -= 1

    def notify_connect(self, kernel_id):
        super().notify_connect(kernel_id)
        self._ever_connected.add(kernel_id)
        self._disconnected.pop(kernel_id, None)

    def notify_disconnect(self, kernel_id):
        super().notify_disconnect(kernel_id)
        if kernel_id in self._ever_connected and self._kernel_connections.get(kernel_id, 0) <= 0:
            self._disconnected[kernel_id] = time.monotonic()

    def remove_kernel(self, kernel_id):
        self._ever_connected.discard(kernel_id)
        self._disconnected.pop(kernel_id, None)
        self._page_client.pop(kernel_id, None)
        return super().remove_kernel(kernel_id)

    # --- browsers: clients that fetch a page's assets -------------------------------------------

    def page_served(self, kernel_id: str, client: tuple, asked: float) -> None:
        """Note that ``client`` asked at ``asked`` (``time.monotonic()``) for the page of ``kernel_id``."""
        self._page_client[kernel_id] = (client, asked)

    def asset_fetched(self, client: tuple) -> None:
        """Note that ``client`` fetched one of Voila's scripts, styles or themes: a browser."""
        self._asset_seen[client] = time.monotonic()

    def from_browser(self, kernel_id: str) -> bool:
        """Whether the client that got this kernel's page has fetched an asset since it asked for it."""
        client, asked = self._page_client.get(kernel_id, (None, None))
        return client is not None and self._asset_seen.get(client, -1.0) >= asked

    # --- pages that never connect --------------------------------------------------------------

    def _start_connect_checker(self) -> None:
        if self._connect_checker is None and (self.connect_timeout > 0 or self.disconnect_timeout > 0):
            self._connect_checker = PeriodicCallback(self.check_pages, 1000 * self.connect_check_interval)
            self._connect_checker.start()

    async def check_pages(self) -> None:
        """Shut down the kernels no page connected to and those whose pages have gone."""
        if self.connect_timeout > 0:
            await self.shut_down_unconnected()
        if self.disconnect_timeout > 0:
            await self.shut_down_disconnected()

    # --- pages that have gone -------------------------------------------------------------------

    def disconnected_kernel_ids(self, now: float | None = None) -> list[str]:
        """Visitors' kernels whose pages all closed their websockets at least ``disconnect_timeout``
        seconds before ``now`` (``time.monotonic()``) and have not reconnected."""
        now = time.monotonic() if now is None else now
        alive = set(self.list_kernel_ids())
        return [kernel_id for kernel_id, since in self._disconnected.items()
                if kernel_id in alive and self._kernel_connections.get(kernel_id, 0) <= 0
                and now - since >= self.disconnect_timeout]

    async def shut_down_disconnected(self) -> None:
        """Shut down the kernels of :meth:`disconnected_kernel_ids`."""
        alive = set(self.list_kernel_ids())
        self._disconnected = {k: t for k, t in self._disconnected.items() if k in alive}
        for kernel_id in self.disconnected_kernel_ids():
            self._disconnected.pop(kernel_id, None)
            self.log.warning("Culling kernel %s: its page has gone (no websocket for %.0f s)", kernel_id,
                             self.disconnect_timeout)
            try:
                await ensure_async(self.shutdown_kernel(kernel_id))
            except Exception:  # noqa: BLE001 - already gone, or its process is stuck
                self.log.exception("could not shut down kernel %s", kernel_id)

    def unconnected_kernel_ids(self) -> list[str]:
        """Visitors' kernels no page has connected to, idle for ``connect_timeout`` seconds."""
        now = None
        out = []
        for kernel_id in self.visitor_kernel_ids():
            if kernel_id in self._ever_connected:
                continue
            kernel = self._kernels.get(kernel_id)
            last = getattr(kernel, "last_activity", None)
            if kernel is None or last is None or getattr(kernel, "execution_state", None) == "busy":
                continue  # still starting or rendering its page
            if now is None:
                now = datetime.now(timezone.utc)  # as jupyter_server stamps last_activity
            timeout = self.browser_connect_timeout if self.from_browser(kernel_id) else self.connect_timeout
            if now - last >= timedelta(seconds=timeout):
                out.append(kernel_id)
        return out

    async def shut_down_unconnected(self) -> None:
        """Shut down the kernels of :meth:`unconnected_kernel_ids`."""
        alive = set(self.list_kernel_ids())
        self._ever_connected &= alive
        for kernel_id in set(self._page_client) - alive:
            del self._page_client[kernel_id]
        clients = {client for client, _ in self._page_client.values()}
        self._asset_seen = {c: t for c, t in self._asset_seen.items() if c in clients}
        for kernel_id in self.unconnected_kernel_ids():
            browser = self.from_browser(kernel_id)
            self.log.warning("Culling kernel %s: no page connected to it within %.0f s of its last message (%s)",
                             kernel_id, self.browser_connect_timeout if browser else self.connect_timeout,
                             "its client fetched the page's assets" if browser else "its client fetched no asset")
            try:
                await ensure_async(self.shutdown_kernel(kernel_id))
            except Exception:  # noqa: BLE001 - already gone, or its process is stuck: the next round tries
                self.log.exception("could not shut down kernel %s", kernel_id)

    async def shutdown_all(self, *args, **kwargs):
        if self._connect_checker is not None:
            self._connect_checker.stop()
        return await super().shutdown_all(*args, **kwargs)


_KERNEL_ID = re.compile(r'"kernelId":\s*"([0-9a-f-]{36})"')
"""The kernel id in the page config of Voila's page."""


def _client(handler) -> tuple:
    return handler.request.remote_ip, handler.request.headers.get("User-Agent", "")


class CappedVoilaHandler(TornadoVoilaHandler):
    """Voila's page, or the 'server is full' page when :class:`SkyriskKernelManager` is at its cap."""

    _asked = 0.0
    _kernel_seen = False

    def write(self, chunk):
        if not self._kernel_seen and isinstance(chunk, (str, bytes)):
            text = chunk if isinstance(chunk, str) else chunk.decode("utf-8", "replace")
            m = _KERNEL_ID.search(text)
            if m and hasattr(self.kernel_manager, "page_served"):
                self._kernel_seen = True
                self.kernel_manager.page_served(m.group(1), _client(self), self._asked)
        return super().write(chunk)

    @web.authenticated
    async def get(self, path=None):
        self._asked = time.monotonic()
        manager = self.kernel_manager
        if not path and getattr(manager, "is_full", None) and manager.is_full():
            return self._refuse(manager.visitor_kernels())
        try:
            await super().get(path)
        except ServerFull as exc:
            if self._headers_written:
                raise
            self.clear()
            return self._refuse(exc.kernels)

    def _refuse(self, kernels: int) -> None:
        self.log.warning("Server full (%d visitors' kernels): refused a page to %s", kernels, self.request.remote_ip)
        self.set_status(503, "Server Full")
        self.set_header("Content-Type", "text/html; charset=UTF-8")
        self.set_header("Retry-After", str(RETRY_AFTER))
        self.set_header("Cache-Control", "no-cache, no-store, must-revalidate")
        self.finish(FULL_PAGE.format(kernels=kernels, retry=RETRY_AFTER))


class SkyriskVoila(Voila):
    """Voila with :class:`SkyriskKernelManager` under its pool and the capped page handler."""

    def initialize(self, argv=None):
        super().initialize(argv)
        self._take_token_from_environment()
        configured = self.voila_configuration.multi_kernel_manager_class
        if not (isinstance(configured, type) and issubclass(configured, SkyriskKernelManager)):
            # The cap and the culling live in the kernel manager: another one would drop them unsaid.
            self.voila_configuration.multi_kernel_manager_class = SkyriskKernelManager

    def _take_token_from_environment(self):
        """``--token`` with the secret in ``JUPYTER_TOKEN`` (or a file named by ``JUPYTER_TOKEN_FILE``),
        as ``skyrisk app --token SECRET`` passes it: the token is taken as Voila's own and the two
        variables leave the environment, so that no kernel, started later from it, inherits the secret."""
        secret = os.environ.pop("JUPYTER_TOKEN", None)
        path = os.environ.pop("JUPYTER_TOKEN_FILE", None)
        if secret is None and path:
            with open(path, encoding="utf-8") as fh:
                secret = fh.read()
        if secret and self.token is None and self.auto_token:
            self.token = secret

    def init_handlers(self):
        out = []
        for h in super().init_handlers():
            if h[1] is TornadoVoilaHandler:
                h = (h[0], CappedVoilaHandler, *h[2:])
            elif any(part in h[0] for part in _ASSET_PATHS):
                h = (h[0], _asset_handler(h[1]), *h[2:])
            out.append(h)
        return out


_ASSET_PATHS = ("/voila/static/", "/voila/templates/", "/voila/labextensions/", "/voila/api/themes/")
"""Voila's URLs of the page's scripts, styles and themes: what a browser fetches and a link preview does not."""


def _asset_handler(cls):
    """``cls`` that also tells the kernel manager its client is a browser."""

    class AssetHandler(cls):
        def prepare(self):
            manager = self.settings.get("kernel_manager")
            if hasattr(manager, "asset_fetched"):
                manager.asset_fetched(_client(self))
            return super().prepare()

    AssetHandler.__name__ = AssetHandler.__qualname__ = f"Browser{cls.__name__}"
    return AssetHandler


def main(argv=None) -> None:
    """``python -m skyrisk.dashboard.serve NOTEBOOK [Voila's options]``."""
    SkyriskVoila.launch_instance(argv)


if __name__ == "__main__":
    main()
