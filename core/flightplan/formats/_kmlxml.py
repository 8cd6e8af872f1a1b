"""What the KML and WPML readers share: safe XML and zip reading, KML names, numbers from text.

Private to :mod:`skyrisk.flightplan.formats` (used by its ``kml`` and ``wpml`` modules).
"""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET
import zipfile

from skyrisk.flightplan.formats._common import PlanFileError, ReadOptions
from skyrisk.flightplan.geojson import short_repr

__all__ = [
    "KML_NAMESPACE",
    "KML_NAMESPACES",
    "check_count",
    "float_text",
    "is_kml",
    "number",
    "split_tag",
    "xml_root",
    "zip_member",
    "zip_names",
]

KML_NAMESPACE = "http://www.opengis.net/kml/2.2"
KML_NAMESPACES = (KML_NAMESPACE, "http://earth.google.com/kml/2.0", "http://earth.google.com/kml/2.1",
                  "http://earth.google.com/kml/2.2", "")
"""Namespaces whose elements are read as KML: OGC KML 2.2, Google's older ones, and none."""

_ENTITY = tuple("<!ENTITY".encode(codec) for codec in ("utf-8", "utf-16-le", "utf-16-be"))


def _max_bytes() -> int:
    from skyrisk.flightplan.formats import MAX_PLAN_BYTES

    return MAX_PLAN_BYTES


def xml_root(data: bytes, where: str) -> ET.Element:
    """The root element of an XML document, refusing entity declarations (entity expansion bombs)."""
    if any(marker in data for marker in _ENTITY):
        raise PlanFileError(f"{where}: declares XML entities (<!ENTITY); KML and WPML need none, and their "
                            "expansion is refused")
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise PlanFileError(f"{where}: is not well-formed XML ({exc})") from None


def zip_names(data: bytes, where: str) -> tuple[zipfile.ZipFile, list[str]]:
    try:
        z = zipfile.ZipFile(io.BytesIO(data))
        return z, z.namelist()
    except (zipfile.BadZipFile, OSError) as exc:
        raise PlanFileError(f"{where}: is not a readable zip archive ({exc})") from None


def zip_member(z: zipfile.ZipFile, name: str, where: str) -> bytes:
    """One member's bytes, refusing one larger than MAX_PLAN_BYTES before (and while) inflating it."""
    limit = _max_bytes()
    info = z.getinfo(name)
    if info.file_size > limit:
        raise PlanFileError(f"{where}: {name} is {info.file_size:,} bytes uncompressed, more than the "
                            f"{limit:,} read")
    try:
        with z.open(info) as f:
            out = f.read(limit + 1)  # the size in the header may lie; never inflate beyond the bound
    except (zipfile.BadZipFile, RuntimeError, NotImplementedError, OSError, EOFError) as exc:
        raise PlanFileError(f"{where}: {name} cannot be extracted ({exc})") from None
    if len(out) > limit:
        raise PlanFileError(f"{where}: {name} inflates to more than the {limit:,} bytes read")
    return out


def split_tag(tag) -> tuple[str, str]:
    """(namespace, local name) of an element's tag; comments and processing instructions give ('', '')."""
    if not isinstance(tag, str):
        return "", ""
    if tag.startswith("{"):
        ns, _, local = tag[1:].partition("}")
        return ns, local
    return "", tag


def number(text: str, what: str) -> float:
    """A finite float from a file's text; a PlanFileError-ready ValueError naming ``what`` otherwise."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ValueError(f"{what} is {short_repr(text)}, not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what} is {short_repr(text)}, not a finite number")
    return value


def float_text(value: float) -> str:
    """Python's shortest round-trip repr: written then read, the same float."""
    return repr(float(value))


def is_kml(el, local: str) -> bool:
    ns, name = split_tag(el.tag)
    return name == local and ns in KML_NAMESPACES


def check_count(n: int, options: ReadOptions, where: str) -> None:
    """Refuse more points than ``max_points`` before building them (read_plan_bytes checks again after)."""
    bound = options.max_points
    if n > bound:
        from skyrisk.flightplan.geojson import KeywordError

        raise KeywordError(f"{where} has {n:,} points, more than the bound of {bound:,} (an assessment takes about "
                           "0.05 ms per segment)", "max_points", "pass {option}N to raise the bound")
