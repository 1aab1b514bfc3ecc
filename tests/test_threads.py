"""One OpenBLAS thread per process unless the user says otherwise (``tfcli/__init__.py``): IPOPT's
MUMPS calls CasADi's OpenBLAS, and tfswing parallelises by processes."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

READ = "import tfcli, os; print(os.environ['OPENBLAS_NUM_THREADS'])"


@pytest.mark.parametrize(("given", "expected"), [(None, "1"), ("3", "3")])
def test_openblas_threads_default_to_one_and_a_users_setting_wins(given, expected):
    environment = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if given is not None:
        environment["OPENBLAS_NUM_THREADS"] = given
    found = subprocess.run(
        [sys.executable, "-c", READ], env=environment, capture_output=True, text=True, check=True
    )
    assert found.stdout.strip() == expected
