"""Check that a built wheel carries every compiled module of the build list.

CI builds the binary wheel (``pip wheel . -w dist``) and runs ``python -m
autopilot.tools.check_wheel dist/hexsitl-*.whl``: a module missing from the wheel would
run interpreted, slower, on every machine it is installed on (no silent fallback).
"""

from __future__ import annotations

import importlib.machinery
import sys
import zipfile
from pathlib import Path

from autopilot.lib import accel_modules, accelerators


def missing_from_wheel(wheel: Path) -> list[str]:
    """Compiled modules (and C kernels) of the build list with no extension in ``wheel``."""
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    suffixes = importlib.machinery.EXTENSION_SUFFIXES
    wanted = [accelerators.module_name(s) for s in accelerators.compiled_sources()]
    wanted += list(accel_modules.C_KERNELS)
    missing = []
    for module in wanted:
        stem = module.replace(".", "/")
        if not any(stem + suffix in names for suffix in suffixes):
            missing.append(module)
    return missing


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python -m autopilot.tools.check_wheel WHEEL", file=sys.stderr)
        return 2
    wheel = Path(argv[0])
    if not wheel.is_file():
        print(f"check_wheel: {wheel}: no such file", file=sys.stderr)
        return 2
    missing = missing_from_wheel(wheel)
    if missing:
        print(f"check_wheel: {wheel.name} lacks {len(missing)} compiled modules: "
              + ", ".join(missing), file=sys.stderr)  # fmt: skip
        return 1
    n = len(accelerators.compiled_sources()) + len(accel_modules.C_KERNELS)
    print(f"check_wheel: {wheel.name} holds all {n} compiled modules")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
