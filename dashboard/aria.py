"""Accessible names for the parts of the page that the widget libraries leave without one.

Two kinds of control reach the page nameless, and neither library has a Python option for it
(checked with axe-core in tests/test_browser_access.py; ipywidgets 8.1, ipyleaflet 0.20):

* **slider handles**: ipywidgets draws a ``FloatSlider`` with noUiSlider, whose handle
  (``div.noUi-handle``, role ``slider``) is what the keyboard focuses; the widget's
  description is a separate label that nothing ties to it, and ipywidgets passes noUiSlider no
  ``handleAttributes``;
* **the map's draw / edit / remove tools**: Leaflet-Geoman's toolbar buttons are
  ``<a role="button" href="#">`` links whose only text is an icon; their ``title`` sits on the
  wrapping ``div``.

:class:`AccessibleNames` is an invisible widget (anywidget) whose few lines of JavaScript give
each handle its slider's description and tooltip as ``aria-label`` ("r [m]: impact half-width
…"), and each Geoman link the words of :data:`MAP_TOOL_NAMES` (else its ``title``); a
``MutationObserver`` (at most once per animation frame) names what is drawn later, such as the
map of another scenario. Names already set are left alone.
"""

from __future__ import annotations

import anywidget
import traitlets

__all__ = ["AccessibleNames", "MAP_TOOL_NAMES", "ACCESSIBILITY_CSS"]

ACCESSIBILITY_CSS = """
.skyrisk-dashboard :focus-visible { outline: 3px solid #0b5cad !important; outline-offset: 2px !important; }
.skyrisk-dashboard small { font-size: max(12px, 0.85em); }
"""
"""The page's focus ring (every focusable control shows where the keyboard is) and help text of at
least 12 px (``<small>`` in a 13 px widget was 10.8 px)."""

MAP_TOOL_NAMES = {
    "Draw Polyline": "draw a new path: click each vertex, click the last one again to finish",
    "Edit Layers": "edit the path: drag its vertices",
    "Remove Layers": "remove the path: click it",
}
"""Accessible names of Leaflet-Geoman's toolbar buttons, by their English ``title``."""

_ESM = r"""
function name(labels) {
  for (const h of document.querySelectorAll('.widget-slider .noUi-handle:not([aria-label])')) {
    const w = h.closest('.widget-slider');
    const l = w && w.querySelector('.widget-label');
    const text = [(l && l.textContent || '').trim(), (w && w.title || '').trim()].filter(Boolean).join(': ');
    if (text) h.setAttribute('aria-label', text);
  }
  for (const a of document.querySelectorAll('a.leaflet-buttons-control-button:not([aria-label])')) {
    const t = a.closest('[title]');
    const title = t ? t.getAttribute('title') : '';
    const text = (labels.map_tools || {})[title] || title;
    if (text) a.setAttribute('aria-label', text);
  }
}
export default {
  render({ model, el }) {
    let queued = false;
    const apply = () => { queued = false; name(model.get('labels')); };
    const later = () => { if (!queued) { queued = true; requestAnimationFrame(apply); } };
    apply();
    const observer = new MutationObserver(later);
    observer.observe(document.body, { childList: true, subtree: true });
    model.on('change:labels', later);
    return () => observer.disconnect();
  }
};
"""


class AccessibleNames(anywidget.AnyWidget):
    """Names the page's nameless slider handles and map tools (see the module's docstring).

    Display it once anywhere on the page (it draws nothing). ``labels["map_tools"]`` maps a
    Geoman button's ``title`` to its name (default :data:`MAP_TOOL_NAMES`).
    """

    _esm = traitlets.Unicode(_ESM).tag(sync=True)
    labels = traitlets.Dict().tag(sync=True)

    def __init__(self, **kwargs):
        kwargs.setdefault("labels", {"map_tools": dict(MAP_TOOL_NAMES)})
        super().__init__(**kwargs)
        self.layout.width = self.layout.height = "0px"
        self.add_class("skyrisk-accessible-names")
