"""Run the small oracle cases again with numba's JIT disabled.

With ``NUMBA_DISABLE_JIT=1`` the kernels run as plain Python, so a bug hidden by numba's typing
(integer division, wrap-around indexing, silent casts) shows up as a mismatch with the oracle.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent


@pytest.mark.slow  # the small oracle cases again in a process without JIT: over a minute
@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="already running without JIT")
def test_small_oracles_pass_without_jit():
    env = os.environ | {"NUMBA_DISABLE_JIT": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "small_oracle", str(TESTS)],
        env=env,
        capture_output=True,
        text=True,
        cwd=TESTS.parent,
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout and "no tests ran" not in proc.stdout
