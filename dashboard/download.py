"""A file the kernel made, saved by the browser at once: :class:`FileDownload`.

A download link (``<a download href="data:…">``) needs a second click after the file is made;
:meth:`FileDownload.save` sends the file's bytes to the page instead, where a few lines of
JavaScript (anywidget) hand them to the browser as a download, as a click on such a link would.
The panel still shows a link to the same file beside the button, for a browser that blocks
downloads a page starts itself.
"""

from __future__ import annotations

import base64

import anywidget
import traitlets

__all__ = ["FileDownload"]

_ESM = r"""
function save(model) {
  const data = model.get('payload');
  if (!data) return;
  const raw = atob(data);
  const bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  const url = URL.createObjectURL(new Blob([bytes], { type: model.get('mime') }));
  const a = document.createElement('a');
  a.href = url;
  a.download = model.get('filename');
  a.style.display = 'none';
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60000);
}
export default {
  render({ model }) {
    const go = () => save(model);
    model.on('change:nonce', go);
    return () => model.off('change:nonce', go);
  }
};
"""


class FileDownload(anywidget.AnyWidget):
    """An invisible widget that makes the browser save what :meth:`save` is given.

    Display it once on the page (it draws nothing). Each :meth:`save` starts one download; a
    page opened later does not repeat an earlier one (the bytes go with the change, the view
    acts on changes only).
    """

    _esm = traitlets.Unicode(_ESM).tag(sync=True)
    filename = traitlets.Unicode("").tag(sync=True)
    mime = traitlets.Unicode("application/octet-stream").tag(sync=True)
    payload = traitlets.Unicode("").tag(sync=True)
    nonce = traitlets.Int(0).tag(sync=True)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.layout.width = self.layout.height = "0px"
        self.add_class("skyrisk-file-download")

    def save(self, filename: str, data: bytes | str, mime: str) -> None:
        """Have the page save ``data`` (bytes, or str as UTF-8) as ``filename`` of type ``mime``."""
        raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
        with self.hold_sync():
            self.filename, self.mime = str(filename), str(mime)
            self.payload = base64.b64encode(raw).decode("ascii")
            self.nonce += 1
