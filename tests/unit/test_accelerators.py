"""No accelerator switches itself off silently: HEXSITL_REQUIRE_ACCEL=1 makes a missing build
(a mypyc-compiled module or a C kernel) an import error; without it one warning line is
printed and the same sources run interpreted."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot.lib import accel_modules, accelerators

# Importing with the extension module blocked (sys.modules[name] = None makes its import
# raise ImportError), as an install without a compiler would see it. The mypyc modules run
# from source here (HEXSITL_PURE_PYTHON=1), so only the kernel's own report can print.
_BLOCKED = """
import sys
sys.modules[{ext!r}] = None
import {user}
print("imported")
"""
CASES = [("autopilot.estimation._ekfkernels", "autopilot.estimation.ekf")]


def _run(ext: str, user: str, require: bool) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != accelerators.REQUIRE_ENV}
    env[accelerators.PURE_ENV] = "1"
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
    lines = [ln for ln in r.stderr.splitlines() if "accelerator" in ln]
    assert len(lines) == 1 and ext in lines[0] and "pure-Python" in lines[0]


def test_required_mode_is_set_in_ci_script() -> None:
    ci = (Path(__file__).resolve().parents[2] / ".ci" / "run").read_text()
    assert f"{accelerators.REQUIRE_ENV}=1" in ci


def test_unavailable_raises_only_when_required(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(accelerators.REQUIRE_ENV, "1")
    with pytest.raises(accelerators.AcceleratorMissing, match="probe"):
        accelerators.unavailable("x", "probe failed")


# --- the mypyc modules: a tree where one listed module has no built extension -------------
def _tree(tmp_path: Path, built: bool) -> Path:
    """A copy of the listed layout with empty sources, every extension built or one not."""
    sources = accelerators.compiled_sources()
    for i, src in enumerate(sources):
        p = tmp_path / src
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("")
        if built or i != len(sources) // 2:
            (p.parent / (p.stem + ".cpython-311-x86_64-linux-gnu.so")).write_text("")
    return tmp_path


def _fresh_switch(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(accelerators, "_selected", None)
    monkeypatch.setattr(accelerators, "_warned", False)
    monkeypatch.setattr(sys, "meta_path", list(sys.meta_path))  # the finder goes away after
    monkeypatch.setattr(
        accelerators.importlib.machinery, "EXTENSION_SUFFIXES", [".cpython-311-x86_64-linux-gnu.so"]
    )


def test_the_list_covers_the_flight_stack_and_the_hot_sim() -> None:
    mods = {accelerators.module_name(s) for s in accelerators.compiled_sources()}
    assert {"autopilot.control.cascade", "autopilot.estimation.ekf", "sim.plant"} <= mods
    assert "autopilot.lib.accelerators" not in mods  # the switch itself stays interpreted
    assert all(not m.endswith("__init__") for m in mods)
    assert accel_modules.C_KERNELS == ("autopilot.estimation._ekfkernels",)


def test_every_hot_module_is_a_compiled_one() -> None:
    """A hot module missing from the compiled list would silently lose its -O2 build."""
    compiled = set(accelerators.compiled_sources())
    assert set(accel_modules.HOT_FILES) <= compiled
    assert {"sim/plant.py", "autopilot/control/mixer.py"} <= set(accel_modules.HOT_FILES)


def test_all_built_runs_compiled_silently(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _fresh_switch(monkeypatch)
    monkeypatch.delenv(accelerators.PURE_ENV, raising=False)
    root = _tree(tmp_path, built=True)
    assert accelerators.not_compiled(root) == []
    assert accelerators.select(root) is True
    assert capsys.readouterr().err == ""


def test_a_missing_module_runs_everything_interpreted_with_one_warning(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _fresh_switch(monkeypatch)
    monkeypatch.delenv(accelerators.PURE_ENV, raising=False)
    monkeypatch.delenv(accelerators.REQUIRE_ENV, raising=False)
    root = _tree(tmp_path, built=False)
    assert len(accelerators.not_compiled(root)) == 1
    n_finders = len(sys.meta_path)
    assert accelerators.select(root) is False
    assert accelerators.select(root) is False  # decided once: no second line
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "mypyc" in lines[0] and "pure-Python" in lines[0]
    assert len(sys.meta_path) == n_finders + 1  # the source finder is in front


def test_a_missing_module_is_an_error_when_required(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _fresh_switch(monkeypatch)
    monkeypatch.delenv(accelerators.PURE_ENV, raising=False)
    monkeypatch.setenv(accelerators.REQUIRE_ENV, "1")
    with pytest.raises(accelerators.AcceleratorMissing, match="not built"):
        accelerators.select(_tree(tmp_path, built=False))


def test_this_checkout_matches_the_requirement() -> None:
    # under CI (HEXSITL_REQUIRE_ACCEL=1) every listed module is built and loaded compiled
    import autopilot.control.cascade as cascade
    import sim.plant as plant

    if accelerators.pure_requested():
        assert not accelerators.is_compiled(cascade) and not accelerators.is_compiled(plant)
    elif accelerators.required():
        assert accelerators.not_compiled() == []
        assert accelerators.is_compiled(cascade) and accelerators.is_compiled(plant)
    else:
        assert accelerators.is_compiled(cascade) == (accelerators.not_compiled() == [])
