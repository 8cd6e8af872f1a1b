"""Argument checks shared by the public functions of ``skyrisk``.

Every check raises :class:`ValueError` whose message names the argument, the value it got and
what would be valid, so that the command line and the dashboard can show it as it is.

Types are checked before values: a number is an ``int``, ``float`` or numpy integer or floating
scalar (or a 0-d array of one); ``True``/``False``, strings such as ``"120"``, complex numbers and
arrays are refused rather than converted, so that a slip at the boundary cannot pass as a value.
An integer too large for a float is refused as such, never raised as ``OverflowError``.
"""

from __future__ import annotations

import decimal
import math
import numbers
from collections.abc import Iterable

import numpy as np

__all__ = [
    "positive_scalar",
    "nonnegative_scalar",
    "finite_scalar",
    "integer_scalar",
    "real_array",
    "vertices_array",
    "choice",
    "printable",
]


def _describe(value) -> str:
    """``value`` for a message: its repr, shortened, with its type when the repr hides it."""
    try:
        text = repr(value)
    except ValueError:  # an int too long for str() (sys.get_int_max_str_digits)
        text = f"<integer of {value.bit_length()} bits>" if isinstance(value, int) else "<unprintable>"
    if len(text) > 80:
        text = text[:77] + "..."
    kind = type(value).__name__
    return text if kind in ("int", "float") else f"{text} ({kind})"


def _real_number(value) -> bool:
    """Whether ``value`` is a real number that is not a bool (numpy scalars included)."""
    return isinstance(value, (numbers.Real, decimal.Decimal)) and not isinstance(value, (bool, np.bool_))


def _unwrap(value):
    """A 0-d numpy array as its scalar; anything else as it is."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value[()]
    return value


def finite_scalar(name: str, value) -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number.

    Booleans, strings, complex numbers and arrays with one or more dimensions are refused (see
    the module docstring); so are integers beyond the float range.
    """
    value = _unwrap(value)
    if not _real_number(value):
        raise ValueError(f"{name} must be a finite number, got {_describe(value)}")
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(
            f"{name} must be a finite number, got an integer beyond the float range "
            f"(about ±1.8e308): {_describe(value)}"
        ) from None
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {_describe(value)}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return out


def integer_scalar(name: str, value, minimum: int | None = None) -> int:
    """Return ``value`` as an int, or raise if it is not an integer (≥ ``minimum`` if given).

    Python and numpy integers (and 0-d integer arrays) are accepted; booleans, floats (even
    ``10.0``) and strings (even ``"10"``) are refused.
    """
    value = _unwrap(value)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        bound = "" if minimum is None else f" ≥ {minimum}"
        raise ValueError(f"{name} must be an integer{bound}, got {_describe(value)}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise ValueError(f"{name} must be an integer ≥ {minimum}, got {out!r}")
    return out


def positive_scalar(name: str, value, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not finite and > 0."""
    out = finite_scalar(name, value)
    if out <= 0.0:
        suffix = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be a finite number > 0{suffix}, got {value!r}")
    return out


def nonnegative_scalar(name: str, value, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not finite and ≥ 0."""
    out = finite_scalar(name, value)
    if out < 0.0:
        suffix = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be a finite number ≥ 0{suffix}, got {value!r}")
    return out


def real_array(name: str, values) -> np.ndarray:
    """Return ``values`` as a float64 array, refusing what is not an array of real numbers.

    Integer and floating arrays (and nested lists of real numbers) are converted; boolean,
    complex, string and object arrays of anything but real numbers are refused, as are ragged
    nested lists and integers beyond the float range. Values are not checked for finiteness.
    """
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(
            f"{name} must be an array of real numbers with rows of equal length, got {_describe(values)}"
        ) from None
    kind = arr.dtype.kind
    if kind in "iuf":
        return np.asarray(arr, dtype=np.float64)
    if kind == "O":
        flat = arr.ravel()
        for k, v in enumerate(flat):
            if not _real_number(v):
                where = f" at index {tuple(int(i) for i in np.unravel_index(k, arr.shape))}" if arr.ndim else ""
                raise ValueError(f"{name} must hold real numbers only; got {_describe(v)}{where}")
        try:
            return np.array([float(v) for v in flat], dtype=np.float64).reshape(arr.shape)
        except OverflowError:
            raise ValueError(
                f"{name} holds an integer beyond the float range (about ±1.8e308)"
            ) from None
    what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "M": "datetimes",
            "m": "time deltas", "V": "structured records"}.get(kind, f"dtype {arr.dtype}")
    raise ValueError(f"{name} must be an array of real numbers, got an array of {what} (dtype {arr.dtype})")


def vertices_array(name: str, vertices, min_vertices: int = 2) -> np.ndarray:
    """Return a polyline's vertices as a C-contiguous (n, 2) float64 array.

    Raises if the values are not real numbers (booleans, complex numbers, strings: see
    :func:`real_array`), if the shape is not (n, 2), if n < ``min_vertices`` or if a coordinate
    is NaN or infinite.
    """
    arr = np.ascontiguousarray(real_array(name, vertices))
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must be an (n, 2) array of x, y coordinates, got shape {arr.shape}")
    if arr.shape[0] < min_vertices:
        raise ValueError(
            f"{name} must have at least {min_vertices} vertices, got {arr.shape[0]}"
        )
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{name} must have finite coordinates; vertex {k} is {arr[k].tolist()}"
        )
    return arr


def choice(name: str, value, valid: Iterable[str]):
    """Return ``value`` if it is one of ``valid``, else raise listing the valid names."""
    valid = tuple(valid)
    if not isinstance(value, str) or value not in valid:
        got = repr(value) if isinstance(value, str) else _describe(value)
        raise ValueError(f"{name} must be one of {', '.join(map(repr, valid))}; got {got}")
    return value


_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def printable(text) -> str:
    """``text`` with every character that is not printable escaped as Python's ``repr`` does.

    For a terminal: an ANSI escape (``\\x1b[2J`` clears the screen), a newline that starts a
    forged line, a carriage return that overwrites one, or a right-to-left override in a plan's
    name or a file's quoted content is shown as its escape (``\\x1b``, ``\\n``, ``\\r``,
    ``\\u202e``) instead of acting. Printable characters, non-ASCII letters and backslashes
    (Windows paths) are kept as they are.

    Parameters
    ----------
    text : object
        Converted with ``str`` first.

    Returns
    -------
    str
        One line of printable characters (``str.isprintable``; the space is printable).
    """
    text = str(text)
    if text.isprintable():
        return text
    out = []
    for ch in text:
        if ch.isprintable():
            out.append(ch)
        elif ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        else:
            code = ord(ch)
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}")
    return "".join(out)
