"""Small helpers shared by the views: errors become messages, and writes do not echo."""

from __future__ import annotations

import contextlib
import functools
import logging

from traitlets import TraitError

__all__ = ["guarded", "Syncing"]

log = logging.getLogger("skyrisk.dashboard")


def guarded(state, fn, on_error=None):
    """``fn`` wrapped so that any exception becomes ``state.message`` (never a traceback).

    Bad input (``TraitError``, ``ValueError``) shows its own message; anything else is logged
    with its traceback and shown as one line. ``on_error()`` then runs (e.g. to put a widget
    back to the state's value), guarded the same way.
    """

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 — the app must never show a traceback
            if isinstance(exc, (TraitError, ValueError)):
                state.show_error(exc)
            else:
                log.exception("dashboard callback %s failed", getattr(fn, "__qualname__", fn))
                state.show_error(f"{type(exc).__name__}: {exc}")
            if on_error is not None:
                try:
                    on_error()
                except Exception as again:  # noqa: BLE001
                    log.exception("dashboard error handler failed")
                    state.show_error(f"{type(again).__name__}: {again}")
            return None

    return wrapper


class Syncing:
    """A flag that is set while a view writes to its own widgets (their observers then ignore it)."""

    def __init__(self):
        self.active = False

    @contextlib.contextmanager
    def hold(self):
        previous, self.active = self.active, True
        try:
            yield
        finally:
            self.active = previous
