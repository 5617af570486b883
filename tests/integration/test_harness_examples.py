"""The docs' example harness tests pass under pytest-xdist with two workers.

They run as a user runs them: a separate pytest over docs/examples/harness_tests with the
plugin (entry point or ``-p``), each worker starting its own vehicles on reserved ports.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.harness_plugin_args import REPO, env_with_repo, plugin_args

pytestmark = pytest.mark.integration
EXAMPLES = REPO / "docs" / "examples" / "harness_tests"


@pytest.mark.timeout(240)
def test_examples_pass_with_two_workers() -> None:
    cmd = [
        sys.executable, "-m", "pytest", str(EXAMPLES), *plugin_args(),
        "-p", "xdist", "-n", "2", "-q", "-p", "no:cacheprovider",
    ]  # fmt: skip
    out = subprocess.run(
        cmd, cwd=REPO, env=env_with_repo(), capture_output=True, text=True, timeout=220
    )
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    n_tests = sum(
        1 for p in EXAMPLES.glob("test_*.py") for line in p.read_text().splitlines()
        if line.startswith("def test_")
    )  # fmt: skip
    assert n_tests == 4
    assert f"{n_tests} passed" in text, text
