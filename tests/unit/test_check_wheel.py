"""The wheel check names every compiled module a wheel lacks."""

from __future__ import annotations

import importlib.machinery
import zipfile
from pathlib import Path

from autopilot.lib import accel_modules, accelerators
from autopilot.tools.check_wheel import main, missing_from_wheel

SUFFIX = importlib.machinery.EXTENSION_SUFFIXES[0]


def _wheel(path: Path, modules: list[str]) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        for m in modules:
            z.writestr(m.replace(".", "/") + SUFFIX, b"")
            z.writestr(m.replace(".", "/") + ".py", b"")
    return path


def _all() -> list[str]:
    mods = [accelerators.module_name(s) for s in accelerators.compiled_sources()]
    return mods + list(accel_modules.C_KERNELS)


def test_a_complete_wheel_passes(tmp_path: Path) -> None:
    wheel = _wheel(tmp_path / "ok.whl", _all())
    assert missing_from_wheel(wheel) == []
    assert main([str(wheel)]) == 0


def test_a_wheel_without_one_module_fails_naming_it(tmp_path: Path, capsys: object) -> None:
    mods = [m for m in _all() if m != "sim.plant"]
    wheel = _wheel(tmp_path / "bad.whl", mods)
    assert missing_from_wheel(wheel) == ["sim.plant"]
    assert main([str(wheel)]) == 1


def test_a_pure_python_wheel_lacks_everything(tmp_path: Path) -> None:
    with zipfile.ZipFile(tmp_path / "pure.whl", "w") as z:
        z.writestr("sim/plant.py", b"")
    assert len(missing_from_wheel(tmp_path / "pure.whl")) == len(_all())
    assert main([str(tmp_path / "missing.whl")]) == 2
