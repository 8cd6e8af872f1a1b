"""A preheated kernel's wait for its visitor, without importing Voila into the kernel.

``make app`` preheats kernels (``--preheat_kernel``): each runs the notebook before anyone asks,
then waits in its last cell until Voila hands it to a visitor, so that the idle culler's clock
starts when the visitor arrives. Voila's own helper, ``voila.utils.wait_for_request``, imports
Voila's server side (jupyter_server, nbconvert: about 44 MiB and seconds of CPU in every pooled
kernel) to do so. :func:`wait_for_visitor` speaks the same protocol with the ``websockets``
client only: it connects to Voila's query socket for this kernel (``<ws_base_url>voila/query/<kernel
id>``, from the variables Voila sets in the kernel's environment), receives the visitor's
request as JSON and puts it into the environment, as Voila's helper does. Outside a preheated
kernel it returns at once.
"""

from __future__ import annotations

import json
import logging
import os

__all__ = ["wait_for_visitor"]

log = logging.getLogger(__name__)


def _query_url() -> str | None:
    kernel_id = os.environ.get("VOILA_KERNEL_ID")
    if not kernel_id:
        return None
    protocol = os.environ.get("VOILA_WS_PROTOCOL", "ws")
    host = os.environ.get("VOILA_APP_IP", "127.0.0.1")
    port = os.environ.get("VOILA_APP_PORT", "8866")
    base = os.environ.get("VOILA_WS_BASE_URL", os.environ.get("VOILA_SERVER_URL", "/"))
    return f"{protocol}://{host}:{port}{base}voila/query/{kernel_id}"


def wait_for_visitor(open_timeout: float = 5.0) -> dict:
    """Block until Voila gives this preheated kernel to a visitor; the request's variables (also set
    in ``os.environ``), or {} when the kernel is not preheated or the query socket cannot be reached."""
    if os.environ.get("VOILA_PREHEAT", "False") == "False":
        return {}
    url = _query_url()
    if url is None:
        return {}
    from websockets.sync.client import connect

    try:
        with connect(url, open_timeout=open_timeout) as ws:
            text = ws.recv()
    except Exception as exc:  # noqa: BLE001 - as Voila's helper: warn, and let the page run
        log.warning("could not reach Voila's query socket %s: %s", url, exc)
        return {}
    info = {str(k): str(v) for k, v in json.loads(text).items()}
    os.environ.update(info)
    return info
