"""``skyrisk app``: its options become the Voila server ``make app`` has always run, bad ones are
refused in one line, and the launcher it names serves the notebook shipped inside the package.

The server itself is started from an installed wheel in tests/test_wheel.py (slow)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from skyrisk.cli import main

ROOT = Path(__file__).resolve().parents[1]

# What the Makefile's app target passed to Voila before it called skyrisk app (its defaults).
MAKE_APP_VOILA_OPTIONS = [
    "--no-browser", "--port=8866", "--Voila.ip=127.0.0.1", "--show_tracebacks=False", "--strip_sources=True",
    "--preheat_kernel=True", "--pool_size=1", "--VoilaKernelManager.fill_delay=10",
    "--Voila.tornado_settings=disable_check_xsrf=True",
    "--MappingKernelManager.cull_idle_timeout=600", "--MappingKernelManager.cull_interval=60",
    "--MappingKernelManager.cull_connected=True",
    "--SkyriskKernelManager.max_kernels=12", "--SkyriskKernelManager.connect_timeout=40",
    "--VoilaExecutor.iopub_timeout=60",
]


@pytest.fixture
def launched(monkeypatch):
    """Run ``skyrisk app`` with the exec caught: the command and environment it would become."""
    calls = []

    def execve(path, argv, env):
        calls.append((path, argv, env))
        raise SystemExit(0)

    monkeypatch.setattr(os, "execve", execve)

    def run(*argv):
        with pytest.raises(SystemExit):
            main(["app", *argv])
        (_path, command, env), = calls[-1:]
        return command, env
    return run


def test_defaults_are_make_app_s_server(launched, capsys):
    command, env = launched()
    assert command[:4] == [sys.executable, "-m", "skyrisk.dashboard.launch", "--"]
    assert command[4:] == MAKE_APP_VOILA_OPTIONS
    assert capsys.readouterr().out == "skyrisk dashboard: http://127.0.0.1:8866/\n"
    assert "SKYRISK_OFFLINE" not in env or env["SKYRISK_OFFLINE"] == os.environ.get("SKYRISK_OFFLINE")


@pytest.mark.parametrize("host, token, warned", [
    ("127.0.0.1", [], False), ("localhost", [], False), ("::1", [], False),
    ("0.0.0.0", [], True), ("192.0.2.7", [], True), ("0.0.0.0", ["--token"], False),
    ("0.0.0.0", ["--", "--token"], False), ("0.0.0.0", ["--", "--token=s3cret"], False),  # make app's VOILA_ARGS
    ("0.0.0.0", ["--", "--Voila.base_url=/x/"], True),
])
def test_serving_beyond_this_machine_without_a_token_is_warned_of(launched, caplog, host, token, warned):
    with caplog.at_level("WARNING", logger="skyrisk"):
        launched("--host", host, *token)
    said = caplog.text
    assert ("no --token" in said and host in said) == warned, said


def test_every_knob_reaches_voila(launched):
    command, env = launched("--host", "0.0.0.0", "--port", "9001", "--pool", "0", "--fill-delay", "2.5",
                            "--cull-idle", "0", "--cull-interval", "5", "--connect-timeout", "0",
                            "--max-kernels", "3", "--no-worker", "--offline", "--token", "s3cret",
                            "--", "--Voila.base_url=/skyrisk/")
    assert command[3:5] == ["--no-worker", "--"]
    options = command[5:]
    for expected in ("--port=9001", "--Voila.ip=0.0.0.0", "--pool_size=0", "--VoilaKernelManager.fill_delay=2.5",
                     "--MappingKernelManager.cull_idle_timeout=0", "--MappingKernelManager.cull_interval=5",
                     "--SkyriskKernelManager.connect_timeout=0", "--SkyriskKernelManager.max_kernels=3",
                     "--token"):
        assert expected in options
    assert options[-1] == "--Voila.base_url=/skyrisk/" and env["SKYRISK_OFFLINE"] == "1"
    # The secret goes in the server's environment, not on a command line every user's ps shows.
    assert env["JUPYTER_TOKEN"] == "s3cret" and not [a for a in command if "s3cret" in a]


def test_token_without_a_value_lets_voila_generate_one(launched, monkeypatch):
    monkeypatch.setenv("JUPYTER_TOKEN", "from-the-shell")
    monkeypatch.setenv("JUPYTER_TOKEN_FILE", "/tmp/token")
    command, env = launched("--token")
    assert command[-1] == "--token" and "JUPYTER_TOKEN" not in env and "JUPYTER_TOKEN_FILE" not in env
    command, env = launched()
    assert not [a for a in command if a.startswith("--token")] and env["JUPYTER_TOKEN"] == "from-the-shell"


@pytest.mark.parametrize("argv, message", [
    (["--port", "0"], "argument --port: must be 1-65535; got 0"),
    (["--port", "70000"], "argument --port: must be 1-65535; got 70000"),
    (["--port", "http"], "argument --port: must be a whole number; got 'http'"),
    (["--pool", "-1"], "argument --pool: must be at least 0; got -1"),
    (["--max-kernels", "0"], "argument --max-kernels: must be at least 1; got 0"),
    (["--cull-interval", "0"], "argument --cull-interval: must be a finite number of seconds, greater than 0"),
    (["--cull-idle", "nan"], "argument --cull-idle: must be a finite number of seconds, at least 0"),
    (["--fill-delay", "-3"], "argument --fill-delay: must be a finite number of seconds, at least 0"),
    (["--host", "a b"], "argument --host: must be an address or host name without spaces"),
])
def test_bad_options_are_refused_in_one_line(argv, message, capsys, monkeypatch):
    monkeypatch.setattr(os, "execve", lambda *a: pytest.fail("launched despite a bad option"))
    with pytest.raises(SystemExit) as info:
        main(["app", *argv])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.count("\n") == 1 and message in err


def test_voila_options_must_follow_the_separator(capsys, monkeypatch):
    monkeypatch.setattr(os, "execve", lambda *a: pytest.fail("launched despite a stray argument"))
    assert main(["app", "notebook.ipynb"]) == 2
    assert "options for Voila go after --; got 'notebook.ipynb'" in capsys.readouterr().err


def test_the_command_imports_no_dashboard():
    code = ("import json, sys, skyrisk.cli; skyrisk.cli._parser(); "
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith(('skyrisk.dashboard', 'voila', 'ipywidgets')))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert json.loads(out) == []


def test_the_launcher_copies_the_packaged_notebook(tmp_path):
    from skyrisk.dashboard.launch import copy_app_notebook

    path = copy_app_notebook(tmp_path)
    assert path == tmp_path / "app.ipynb" and path.read_bytes() == (ROOT / "dashboard" / "app.ipynb").read_bytes()


def test_make_app_calls_skyrisk_app_with_its_variables():
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    run = subprocess.run(["make", "-n", "-o", ".venv/.installed", "app", "PORT=9123", "HOST=0.0.0.0", "POOL=3",
                          "WORKER=0", "MAX_KERNELS=5", "VOILA_ARGS=--token"], cwd=ROOT, capture_output=True, text=True,
                         check=True)
    line = " ".join(run.stdout.replace("\\\n", " ").split())
    assert ("skyrisk app --port 9123 --host 0.0.0.0 --pool 3 --fill-delay 10 --cull-idle 600 --cull-interval 60 "
            "--connect-timeout 40 --max-kernels 5 --no-worker -- --token") in line


@pytest.mark.slow  # imports Voila and the Jupyter server (3 s), which the quick tier's other tests here need not
@pytest.mark.parametrize("source", ["env", "file"])
def test_the_server_takes_the_token_out_of_the_kernels_environment(monkeypatch, tmp_path, source):
    # skyrisk app --token SECRET hands the secret over in JUPYTER_TOKEN: the server takes it as its
    # token and removes it (and JUPYTER_TOKEN_FILE) from the environment its kernels copy.
    from skyrisk.dashboard.serve import SkyriskVoila

    if source == "env":
        monkeypatch.setenv("JUPYTER_TOKEN", "s3cret")
    else:
        (tmp_path / "token").write_text("s3cret", encoding="utf-8")
        monkeypatch.setenv("JUPYTER_TOKEN_FILE", str(tmp_path / "token"))
    app = SkyriskVoila()
    app.auto_token = True  # Voila's --token flag
    app._take_token_from_environment()
    assert app.token == "s3cret"
    assert "JUPYTER_TOKEN" not in os.environ and "JUPYTER_TOKEN_FILE" not in os.environ
    other = SkyriskVoila()  # no --token: no token is made up from a leftover variable
    other._take_token_from_environment()
    assert other.token is None
