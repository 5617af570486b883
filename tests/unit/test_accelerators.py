"""The C accelerators cannot switch themselves off silently: HEXSITL_REQUIRE_ACCEL=1 makes a
missing build or a failed probe an import error; without it one warning line is printed."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from autopilot.lib import accelerators

# Importing with the extension module blocked (sys.modules[name] = None makes its import
# raise ImportError), as an install without a compiler would see it.
_BLOCKED = """
import sys
sys.modules[{ext!r}] = None
import {user}
print("imported")
"""
CASES = [
    ("autopilot.control._fastinner", "autopilot.control.cascade"),
    ("sim._fastplant", "sim.plant"),
    ("autopilot.estimation._ekfkernels", "autopilot.estimation.ekf"),
]


def _run(ext: str, user: str, require: bool) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != accelerators.REQUIRE_ENV}
    if require:
        env[accelerators.REQUIRE_ENV] = "1"
    code = _BLOCKED.format(ext=ext, user=user)
    if user == "autopilot.estimation.ekf":  # the EKF picks its kernels when one is built
        code += "from autopilot.estimation.ekf_kernels import default_kernels\ndefault_kernels()\n"
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60
    )


@pytest.mark.parametrize(("ext", "user"), CASES)
def test_missing_build_fails_when_required(ext: str, user: str) -> None:
    r = _run(ext, user, require=True)
    assert r.returncode != 0
    assert "AcceleratorMissing" in r.stderr and ext in r.stderr


@pytest.mark.parametrize(("ext", "user"), CASES)
def test_missing_build_warns_once_otherwise(ext: str, user: str) -> None:
    r = _run(ext, user, require=False)
    assert r.returncode == 0, r.stderr
    assert "imported" in r.stdout
    lines = [ln for ln in r.stderr.splitlines() if "C accelerator" in ln]
    assert len(lines) == 1 and ext in lines[0] and "pure-Python" in lines[0]


def test_required_mode_is_set_in_ci_script() -> None:
    from pathlib import Path

    ci = (Path(__file__).resolve().parents[2] / ".ci" / "run").read_text()
    assert f"{accelerators.REQUIRE_ENV}=1" in ci


def test_unavailable_raises_only_when_required(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(accelerators.REQUIRE_ENV, "1")
    with pytest.raises(accelerators.AcceleratorMissing, match="probe"):
        accelerators.unavailable("x", "probe failed")
