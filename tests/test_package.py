import os
import subprocess
import sys

import pytest

PRINT_POLICY = "import bench, os; print(os.environ['OMP_WAIT_POLICY'])"


@pytest.mark.parametrize(("given", "expected"), [(None, "PASSIVE"), ("ACTIVE", "ACTIVE")])
def test_import_sets_omp_wait_policy_unless_given(given: str | None, expected: str):
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    result = subprocess.run(
        [sys.executable, "-c", PRINT_POLICY], env=env, capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == expected
