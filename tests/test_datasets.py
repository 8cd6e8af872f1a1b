"""The data registry (skyrisk.datasets) and ``skyrisk data``: where each real data set comes from,
where it is found, and its download, tested without the internet on a local HTTP server.

The registry's hashes are checked against ../shared/data (skipped when absent). Downloads go to a
server on 127.0.0.1 that serves a small file written here, and count its requests.
"""

from __future__ import annotations

import hashlib
import http.server
import json
import re
import threading
from pathlib import Path

import pytest

from skyrisk import datasets
from skyrisk.cli import main
from skyrisk.datasets import (
    DATA_DIR_ENV,
    DATASETS,
    DataSet,
    MissingDataError,
    data_dir,
    data_file,
    data_table,
    download,
)

SMALL = b"rute_100m sum\n22536006661600 9\n22536006661700 7\n"  # an SSB-style grid of two cells
SMALL_SHA256 = hashlib.sha256(SMALL).hexdigest()


@pytest.fixture
def server(tmp_path):
    """An HTTP server on 127.0.0.1 serving tmp_path/served; ``.url(name)``, ``.requests`` (paths asked)."""
    folder = tmp_path / "served"
    folder.mkdir()
    (folder / "small.csv").write_bytes(SMALL)
    requests: list[str] = []

    class Handler(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, directory=str(folder), **kwargs)

        def do_GET(self):
            requests.append(self.path)
            super().do_GET()

        def log_message(self, *args):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    httpd.url = lambda name: f"http://127.0.0.1:{httpd.server_port}/{name}"
    httpd.requests = requests
    try:
        yield httpd
    finally:
        httpd.shutdown()
        httpd.server_close()


@pytest.fixture
def no_proxy(monkeypatch):
    for name in ("HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "http_proxy", "https_proxy", "all_proxy"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("NO_PROXY", "127.0.0.1")


@pytest.fixture
def cache_only(tmp_path, monkeypatch):
    """No SKYRISK_DATA_DIR, no checkout folder: the cache (an empty tmp folder) is all there is."""
    monkeypatch.delenv(DATA_DIR_ENV, raising=False)
    monkeypatch.setattr(datasets, "_checkout_data_dir", lambda: None)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache" / "skyrisk"


def small_dataset(url: str, sha256: str = SMALL_SHA256) -> DataSet:
    return DataSet("small_ssb_100m.csv", "two cells", url, sha256, "CC0 (written by this test)", "this test")


# --- the registry ------------------------------------------------------------------------------

def test_registry_names_every_real_data_set_with_its_source_and_licence():
    assert set(DATASETS) == {"norrkoping_scb_100m.geojson", "ockero_scb_100m.geojson", "vastervik_scb_100m.geojson",
                             "paper_norrkoping_density_classes.png", "helsinki_hsy_250m_2020.gpkg",
                             "oslo_ssb_100m_2015.csv"}
    for name, d in DATASETS.items():
        assert d.filename == name and d.url.startswith("https://") and len(d.sha256) == 64
        assert d.licence and d.source and d.title
    assert DATASETS["helsinki_hsy_250m_2020.gpkg"].licence == "CC BY 4.0"


def test_registry_hashes_are_those_of_the_shared_files(shared_data):
    for name, d in DATASETS.items():
        assert hashlib.sha256((shared_data / name).read_bytes()).hexdigest() == d.sha256, name


def test_the_given_folder_is_read_and_nothing_is_downloaded_into_it(tmp_path, monkeypatch, server, no_proxy):
    monkeypatch.setenv(DATA_DIR_ENV, str(tmp_path))
    monkeypatch.setitem(DATASETS, "small_ssb_100m.csv", small_dataset(server.url("small.csv")))
    with pytest.raises(MissingDataError, match=rf"not in {DATA_DIR_ENV}=.*download it from http://127\.0\.0\.1\S* "
                                               rf"into {re.escape(str(tmp_path))}, the folder {DATA_DIR_ENV} names$"):
        data_file("small_ssb_100m.csv")
    assert server.requests == [] and data_dir() == tmp_path
    (tmp_path / "small_ssb_100m.csv").write_bytes(SMALL)
    assert data_file("small_ssb_100m.csv") == (tmp_path / "small_ssb_100m.csv").resolve()
    assert server.requests == []


def test_a_local_copy_with_another_hash_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv(DATA_DIR_ENV, str(tmp_path))
    monkeypatch.setitem(DATASETS, "small_ssb_100m.csv", small_dataset("https://example.invalid/small.csv"))
    (tmp_path / "small_ssb_100m.csv").write_bytes(SMALL + b"22536006662000 7\n")
    with pytest.raises(MissingDataError, match="is not the published small_ssb_100m.csv .* remove it"):
        data_file("small_ssb_100m.csv")


def test_an_unknown_name_lists_the_data_sets():
    with pytest.raises(ValueError, match="data set must be one of 'norrkoping_scb_100m.geojson'.*got 'x.csv'"):
        data_file("x.csv")


def test_missing_data_is_a_file_not_found_and_a_value_error():
    assert issubclass(MissingDataError, FileNotFoundError) and issubclass(MissingDataError, ValueError)


# --- downloads (a local HTTP server) -----------------------------------------------------------

def test_first_use_downloads_into_the_cache_then_reads_it_there(cache_only, monkeypatch, server, no_proxy):
    monkeypatch.setitem(DATASETS, "small_ssb_100m.csv", small_dataset(server.url("small.csv")))
    path = data_file("small_ssb_100m.csv")
    assert path == (cache_only / "small_ssb_100m.csv").resolve() and path.read_bytes() == SMALL
    assert server.requests == ["/small.csv"]
    assert data_file("small_ssb_100m.csv") == path and server.requests == ["/small.csv"]  # cached
    assert data_dir() == cache_only


def test_a_download_with_another_hash_is_refused_and_not_kept(tmp_path, server, no_proxy):
    wrong = small_dataset(server.url("small.csv"), sha256="0" * 64)
    with pytest.raises(MissingDataError, match=r"SHA-256 differs from the published file's.*download it from"):
        download(wrong, tmp_path / "into")
    assert server.requests == ["/small.csv"]
    assert not (tmp_path / "into" / "small_ssb_100m.csv").exists()


def test_a_failed_download_says_where_to_get_the_file_in_one_line(tmp_path, server, no_proxy):
    with pytest.raises(MissingDataError) as info:
        download(small_dataset(server.url("nowhere.csv")), tmp_path)
    text = str(info.value)
    assert "\n" not in text and "downloading it failed" in text and "404" in text
    assert server.url("nowhere.csv") in text and DATA_DIR_ENV in text


def test_a_download_that_succeeds_is_the_served_file(tmp_path, server, no_proxy):
    path = download(small_dataset(server.url("small.csv")), tmp_path / "new")
    assert path.read_bytes() == SMALL and path.parent == (tmp_path / "new").resolve()


def test_fetch_false_never_downloads(cache_only, monkeypatch, server, no_proxy):
    monkeypatch.setitem(DATASETS, "small_ssb_100m.csv", small_dataset(server.url("small.csv")))
    with pytest.raises(MissingDataError, match="is not in"):
        data_file("small_ssb_100m.csv", fetch=False)
    assert server.requests == []


# --- what reads the registry -------------------------------------------------------------------

def test_scb_scenario_without_its_grid_says_how_to_get_it(tmp_path, monkeypatch):
    from skyrisk.scenarios import get_scenario

    monkeypatch.setenv(DATA_DIR_ENV, str(tmp_path))
    with pytest.raises(ValueError) as info:
        get_scenario("ockero")
    text = str(info.value)
    assert "\n" not in text and DATASETS["ockero_scb_100m.geojson"].url in text
    assert DATA_DIR_ENV in text and "pass grid_path" in text


def test_scb_scenario_reads_the_registry_s_folder(shared_data, monkeypatch):
    from skyrisk.scenarios import get_scenario

    monkeypatch.setenv(DATA_DIR_ENV, str(shared_data))
    s = get_scenario("ockero")
    assert s.source == str((shared_data / "ockero_scb_100m.geojson").resolve())
    assert s.grid.total == pytest.approx(19_182)


def test_listing_the_scenarios_downloads_nothing(cache_only, monkeypatch):
    from skyrisk.scenarios import scenarios_table

    def refuse(*args, **kwargs):
        raise AssertionError("scenarios_table downloaded")

    monkeypatch.setattr(datasets, "download", refuse)
    rows = {r["name"]: r for r in scenarios_table()}
    assert rows["norrkoping"]["available"] is False and rows["synthetic-city"]["available"] is True


def test_data_table_shows_presence_and_place(tmp_path, monkeypatch, shared_data):
    monkeypatch.setenv(DATA_DIR_ENV, str(shared_data))
    rows = {r["name"]: r for r in data_table()}
    assert all(r["present"] and r["problem"] is None for r in rows.values())
    assert rows["oslo_ssb_100m_2015.csv"]["path"] == str((shared_data / "oslo_ssb_100m_2015.csv").resolve())
    monkeypatch.setenv(DATA_DIR_ENV, str(tmp_path))
    rows = {r["name"]: r for r in data_table()}
    assert not any(r["present"] for r in rows.values())
    assert rows["oslo_ssb_100m_2015.csv"]["path"] == str(tmp_path / "oslo_ssb_100m_2015.csv")
    assert rows["oslo_ssb_100m_2015.csv"]["problem"] == f"absent from {DATA_DIR_ENV}"


# --- skyrisk data ------------------------------------------------------------------------------

def test_cli_data_list(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(DATA_DIR_ENV, str(tmp_path))
    (tmp_path / "small_ssb_100m.csv").write_bytes(SMALL)
    monkeypatch.setitem(DATASETS, "small_ssb_100m.csv", small_dataset("https://example.invalid/small.csv"))
    assert main(["data", "list"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"data folder: {tmp_path}\n")
    assert "absent   norrkoping_scb_100m.geojson" in out and "present  small_ssb_100m.csv" in out
    assert DATASETS["norrkoping_scb_100m.geojson"].url in out and "CC BY 4.0" in out
    assert main(["data", "list", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["data_dir"] == str(tmp_path)
    rows = {r["name"]: r for r in obj["data_sets"]}
    assert rows["small_ssb_100m.csv"]["present"] is True and rows["ockero_scb_100m.geojson"]["present"] is False
    assert set(rows["ockero_scb_100m.geojson"]) == {"name", "title", "licence", "source", "url", "sha256", "present",
                                                    "path", "problem"}


def test_cli_data_path(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(DATA_DIR_ENV, str(tmp_path))
    assert main(["data", "path"]) == 0
    assert capsys.readouterr().out == f"{tmp_path}\n"
    (tmp_path / "small_ssb_100m.csv").write_bytes(SMALL)
    monkeypatch.setitem(DATASETS, "small_ssb_100m.csv", small_dataset("https://example.invalid/small.csv"))
    assert main(["data", "path", "small_ssb_100m.csv"]) == 0
    assert capsys.readouterr().out == f"{(tmp_path / 'small_ssb_100m.csv').resolve()}\n"
    assert main(["data", "path", "ockero_scb_100m.geojson"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("skyrisk data: error: ockero_scb_100m.geojson")
    assert DATASETS["ockero_scb_100m.geojson"].url in err
    assert main(["data", "path", "nope"]) == 2
    assert "data set must be one of" in capsys.readouterr().err


def test_the_checkout_s_shared_folder_is_the_default(monkeypatch, shared_data):
    monkeypatch.delenv(DATA_DIR_ENV, raising=False)
    assert data_dir() == shared_data.resolve() or Path(data_dir()).samefile(shared_data)
