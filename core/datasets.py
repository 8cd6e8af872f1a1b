"""The real data sets skyrisk reads but does not ship: where they come from, and where they are here.

The population grids of the SCB scenarios (Norrköping, Öckerö, Västervik), the paper's density map,
HSY's Helsinki grid and SSB's Oslo grid are public data sets that are not ours to ship. Each is
listed in :data:`~skyrisk.datasets.DATASETS` with its public source (a URL), its licence and the SHA-256 of the file
skyrisk was tested on, and :func:`~skyrisk.datasets.data_file` finds it:

1. in the folder named by the environment variable ``SKYRISK_DATA_DIR`` (:data:`~skyrisk.datasets.DATA_DIR_ENV`) when it
   is set: a folder that already holds the files (how the tests and CI use ``../shared/data``).
   Nothing is downloaded into it: a file missing there is an error that says where to get it;
2. otherwise, in a checkout, in ``../shared/data`` beside the project when that folder exists;
3. otherwise (or when the checkout's folder lacks the file), in pooch's cache folder for skyrisk
   (``~/.cache/skyrisk`` on Linux, :func:`pooch.os_cache`), where it is downloaded on first use and
   checked against its SHA-256: a file whose hash differs is refused and not kept.

``skyrisk data list`` prints :func:`~skyrisk.datasets.data_table`; ``skyrisk data path`` prints :func:`~skyrisk.datasets.data_dir`.

The published coefficient tables that the tests compare with (Su et al. 2022 Tables I-II, SORA 2.5
Table 2) are transcriptions the code does not read at run time, and the operators' sample files of
``../shared/data/formats`` are test fixtures; neither is listed here.
"""

from __future__ import annotations

import functools
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "DATASETS",
    "DATA_DIR_ENV",
    "DataSet",
    "MissingDataError",
    "data_dir",
    "data_file",
    "data_table",
    "download",
]

DATA_DIR_ENV = "SKYRISK_DATA_DIR"
"""Environment variable: a folder that already holds the data files (nothing is downloaded into it)."""


class MissingDataError(FileNotFoundError, ValueError):
    """A data set is neither in the data folder nor could it be downloaded; the message says how to
    get it. A ``FileNotFoundError`` (the file is not there) and a ``ValueError`` (as every refusal of
    skyrisk's inputs is, so that callers catching either see it)."""


@dataclass(frozen=True)
class DataSet:
    """One public data set: the file skyrisk reads and where it comes from.

    Attributes
    ----------
    filename : str
        Its name in the data folder (the key of :data:`~skyrisk.datasets.DATASETS`).
    title : str
        What it holds, in a few words.
    url : str
        Where it is published (downloaded from there on first use).
    sha256 : str
        SHA-256 of the file, hexadecimal: a download with another hash is refused.
    licence : str
        Its licence, as its publisher states it.
    source : str
        Who publishes it, and through whom skyrisk found it.
    """

    filename: str
    title: str
    url: str
    sha256: str
    licence: str
    source: str


_SCB = ("Statistics Sweden (SCB), 'Totalbefolkning på 100x100 m ruta' (distributed via SLU), as redistributed "
        "by the public research tool undefiened/QRA_tool")
_SCB_LICENCE = "SCB's open grid statistics; the redistributing repository states no licence of its own"
_QRA_RAW = "https://raw.githubusercontent.com/undefiened/QRA_tool"

DATASETS: dict[str, DataSet] = {d.filename: d for d in (
    DataSet("norrkoping_scb_100m.geojson",
            "Norrköping: resident population per 100 m square (column B; 8,325 cells, 117,180 persons)",
            f"{_QRA_RAW}/b6085a31a94a1a4a29c019cc80012352315e4a2a/data/population_nk.geojson",
            "7854344ec1624c15c7ed3a41f69b7aced445973a96af4e31d2fb9e2617713443", _SCB_LICENCE, _SCB),
    DataSet("ockero_scb_100m.geojson",
            "Öckerö: resident population per 100 m square (column B; 1,296 cells, 19,182 persons)",
            f"{_QRA_RAW}/e7b73141865f552ef5b3d7e7a658895d58fe7b96/data/population_ockero.geojson",
            "7be289309982ef4db878b5c82dc8345a8288c08c97d29d0ac2d55f25419a2f94", _SCB_LICENCE, _SCB),
    DataSet("vastervik_scb_100m.geojson",
            "Västervik: resident population per 100 m square (column B; 1,771 cells, 28,773 persons)",
            f"{_QRA_RAW}/HEAD/data/population_vastervik.geojson",
            "73145c68f5799546d9d6356ee90aeb43320968163ec48c91dfdca0e5c7b5dd89", _SCB_LICENCE, _SCB),
    DataSet("paper_norrkoping_density_classes.png",
            "the Norrköping density-class map of the published Pareto experiments (1167×1042 px, RGBA classes)",
            "https://raw.githubusercontent.com/undefiened/hfrm_vs_sora/b5fe75ef42e37f2f2766f4615e58cd982ad93159/"
            "data/density_fixed_scaled.png",
            "0f1ec4bc432d748a1d583a7be7503314678253d8c1d9faa661a8cb6849fbbe68",
            "the paper's public code (undefiened/hfrm_vs_sora) states no licence",
            "Sedov et al.'s public code for the paper, undefiened/hfrm_vs_sora"),
    DataSet("helsinki_hsy_250m_2020.gpkg",
            "central Helsinki: population per 250 m square, 2020 (column population; 92 cells, 71,724 persons)",
            "https://github.com/r5py/r5py.sampledata.helsinki/raw/v1.1.1/data/helsinki_population_grid_2020.gpkg",
            "b421cb753fa00771b0e1d853422a0f485abb81f1bb2961eb832fa498612d7cd4", "CC BY 4.0",
            "Helsinki Region Environmental Services (HSY), via r5py's sample data (r5py/r5py.sampledata.helsinki)"),
    DataSet("oslo_ssb_100m_2015.csv",
            "Oslo: population per 100 m square, 2015 (SSB grid ids; 9,371 cells, 640,797 persons)",
            "https://raw.githubusercontent.com/GeoForum/veiledning08/gh-pages/data/Oslo_bef_100m_2015.csv",
            "ff731203293a6c5764148491882a6fe706fa3c42a43a52bea2ecc8cce7e3e6c8", "open with attribution (SSB)",
            "Statistics Norway (SSB) grid statistics, via GeoForum/veiledning08"),
)}
"""File name → :class:`~skyrisk.datasets.DataSet`: every real data set skyrisk can read without being given a path.

The hashes are those of the files the tests were run on (``../shared/data``). The Helsinki
grid's equals the one its publisher's package states (r5py.sampledata.helsinki 1.1.1); the
Norrköping and Öckerö grids have the byte size of the files at the pinned commits."""


def _checkout_data_dir() -> Path | None:
    """``../shared/data`` beside the project when this module runs from a checkout (the folder
    ``core/`` next to ``pyproject.toml``) and that folder exists; else None."""
    here = Path(__file__).resolve().parent
    if here.name != "core" or not (here.parent / "pyproject.toml").is_file():
        return None
    folder = here.parent.parent / "shared" / "data"
    return folder if folder.is_dir() else None


def _cache_dir() -> Path:
    import pooch

    return Path(pooch.os_cache("skyrisk"))


def _given_dir() -> Path | None:
    value = os.environ.get(DATA_DIR_ENV)
    return Path(value).expanduser() if value else None


def data_dir() -> Path:
    """The folder data files are read from: ``$SKYRISK_DATA_DIR`` when set, else the checkout's
    ``../shared/data`` when it exists, else pooch's cache folder for skyrisk (where downloads go)."""
    return _given_dir() or _checkout_data_dir() or _cache_dir()


def _folders() -> list[Path]:
    """Where :func:`~skyrisk.datasets.data_file` looks, in order (the given folder alone when one is given)."""
    given = _given_dir()
    if given is not None:
        return [given]
    return [f for f in (_checkout_data_dir(), _cache_dir()) if f is not None]


@functools.lru_cache(maxsize=64)
def _sha256_of(path: str, size: int, mtime_ns: int) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _sha256(path: Path) -> str:
    """The file's SHA-256 (hex), computed once per size and modification time."""
    st = path.stat()
    return _sha256_of(str(path), st.st_size, st.st_mtime_ns)


def _dataset(name: str) -> DataSet:
    if name not in DATASETS:
        raise ValueError(f"data set must be one of {', '.join(map(repr, DATASETS))}; got {name!r}")
    return DATASETS[name]


def _local_file(dataset: DataSet) -> Path | None:
    """The first copy of ``dataset`` in :func:`_folders`, or None; a copy whose hash differs is an error."""
    for folder in _folders():
        path = folder / dataset.filename
        if path.is_file():
            if _sha256(path) != dataset.sha256:
                raise MissingDataError(
                    f"{path} is not the published {dataset.filename} (its SHA-256 is {_sha256(path)}, the "
                    f"published file's {dataset.sha256}); remove it to download it again from {dataset.url}, "
                    f"or pass your own file's path explicitly")
            return path.resolve()
    return None


def _how_to_get(dataset: DataSet, why: str) -> str:
    given = _given_dir()
    where = (f"into {given}, the folder {DATA_DIR_ENV} names" + ("" if given.is_dir() else " (it does not exist)")
             if given is not None else f"into a folder and set {DATA_DIR_ENV} to that folder")
    return f"{dataset.filename} ({dataset.title}) is not available: {why}; download it from {dataset.url} {where}"


def download(dataset: DataSet, folder: str | os.PathLike) -> Path:
    """Download ``dataset`` into ``folder`` (created if needed) with pooch, checked against its SHA-256.

    Returns the file's path. An existing file with the right hash is returned without a download.

    Raises
    ------
    MissingDataError
        If the download fails (no network, an HTTP error) or its hash differs from
        ``dataset.sha256`` (the downloaded file is then not kept). The message names the URL and
        :data:`~skyrisk.datasets.DATA_DIR_ENV`.
    """
    import pooch

    try:
        path = pooch.retrieve(dataset.url, known_hash=f"sha256:{dataset.sha256}", fname=dataset.filename,
                              path=folder, progressbar=False)
    except ValueError as exc:  # pooch's hash check
        raise MissingDataError(_how_to_get(dataset, f"the download's SHA-256 differs from the published file's "
                                                    f"({' '.join(str(exc).split())})")) from exc
    except OSError as exc:  # no network, HTTP errors (requests' exceptions are OSErrors), a read-only folder
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise MissingDataError(_how_to_get(dataset, f"downloading it failed ({detail[:200]})")) from exc
    return Path(path).resolve()


def data_file(name: str, *, fetch: bool = True) -> Path:
    """The local path of data set ``name`` (a key of :data:`~skyrisk.datasets.DATASETS`), downloaded on first use.

    Looks in ``$SKYRISK_DATA_DIR`` when set (and nowhere else: nothing is downloaded into it), else
    in the checkout's ``../shared/data`` and in pooch's cache folder, where it is downloaded when
    absent and ``fetch`` is true. Every copy found is checked against the data set's SHA-256.

    Raises
    ------
    ValueError
        If ``name`` is not a data set (the message lists them).
    MissingDataError
        If the file is not there and cannot be downloaded (or ``fetch`` is false, or
        ``SKYRISK_DATA_DIR`` is set); one line naming the URL and ``SKYRISK_DATA_DIR``. Also if a
        copy found has another hash than the published file.
    """
    dataset = _dataset(name)
    path = _local_file(dataset)
    if path is not None:
        return path
    given = _given_dir()
    if given is not None:
        raise MissingDataError(_how_to_get(dataset, f"it is not in {DATA_DIR_ENV}={str(given)!r}"))
    if not fetch:
        raise MissingDataError(_how_to_get(dataset, f"it is not in {' or '.join(map(str, _folders()))}"))
    return download(dataset, _cache_dir())


def data_table() -> list[dict]:
    """One row per data set of :data:`~skyrisk.datasets.DATASETS`, for ``skyrisk data list``; downloads nothing.

    Keys: ``name``, ``title``, ``licence``, ``source``, ``url``, ``sha256``, ``present`` (a copy with
    the published hash was found), ``path`` (where it is, or where it would be downloaded to or
    looked for, as a string) and ``problem`` (why it is not present, or None).
    """
    rows = []
    for name, dataset in DATASETS.items():
        try:
            path, problem = _local_file(dataset), None
        except MissingDataError as exc:
            path, problem = None, str(exc)
        if path is None and problem is None:
            problem = "absent (downloaded on first use)" if _given_dir() is None else f"absent from {DATA_DIR_ENV}"
        rows.append({
            "name": name, "title": dataset.title, "licence": dataset.licence, "source": dataset.source,
            "url": dataset.url, "sha256": dataset.sha256, "present": path is not None,
            "path": str(path if path is not None else _folders()[-1] / name), "problem": problem,
        })
    return rows
