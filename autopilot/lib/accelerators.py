"""The accelerator switch: compiled (mypyc) modules and C kernels, or the same sources interpreted.

The build compiles the modules of ``autopilot.lib.accel_modules`` with mypyc from their one
Python source. :func:`select` runs before any of them is imported (from ``autopilot`` and
``sim``'s ``__init__``) and decides, once per process:

- all compiled modules built: they run;
- ``HEXSITL_PURE_PYTHON=1``: every listed module is imported from its ``.py`` source even
  where it is built (the equivalence test runs the interpreter this way);
- some not built (no compiler at install time): all run interpreted (a compiled module
  cannot import an interpreted sibling it was compiled against), with one warning line on
  stderr -- or, with ``HEXSITL_REQUIRE_ACCEL=1`` (CI), an ImportError, so a missing build can
  never hide behind a silent fallback or a skipped test.

The C kernels (``accel_modules.C_KERNELS``) report their absence through :func:`unavailable`.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
from collections.abc import Sequence
from importlib.machinery import ModuleSpec
from pathlib import Path
from types import ModuleType

from autopilot.lib import accel_modules

REQUIRE_ENV = "HEXSITL_REQUIRE_ACCEL"
PURE_ENV = "HEXSITL_PURE_PYTHON"
ROOT = Path(__file__).resolve().parents[2]
"""The directory holding the ``autopilot`` and ``sim`` packages (source tree or site-packages)."""

_warned = False
_selected: bool | None = None


def required() -> bool:
    """True when every accelerator must load (``HEXSITL_REQUIRE_ACCEL=1``, set by CI)."""
    return os.environ.get(REQUIRE_ENV) == "1"


def pure_requested() -> bool:
    """True when ``HEXSITL_PURE_PYTHON=1`` asks for the interpreted sources."""
    return os.environ.get(PURE_ENV) == "1"


class AcceleratorMissing(ImportError):
    """An accelerator is required but not built, or its probe disagrees with the Python."""


def unavailable(name: str, reason: str) -> None:
    """Report that accelerator ``name`` will not run: raise when required, else one line.

    Only the first missing accelerator of a process prints (one warning line per install),
    and the line says how to make it fatal."""
    global _warned
    if required():
        raise AcceleratorMissing(f"hexsitl: accelerator {name} unavailable: {reason}")
    if not _warned:
        _warned = True
        print(
            f"hexsitl: warning: accelerator {name} unavailable ({reason}); running the "
            f"pure-Python path (set {REQUIRE_ENV}=1 to make this an error)",
            file=sys.stderr,
        )


def compiled_sources(root: Path = ROOT) -> list[str]:
    """The listed sources (posix paths relative to ``root``) that the build compiles."""
    out = set(accel_modules.COMPILED_FILES)
    for pkg in accel_modules.COMPILED_PACKAGES:
        out.update(f"{pkg}/{p.name}" for p in (root / pkg).glob("*.py"))
    out.difference_update(accel_modules.EXCLUDED)
    return sorted(p for p in out if not p.endswith("/__init__.py"))


def module_name(source: str) -> str:
    """``autopilot/control/cascade.py`` -> ``autopilot.control.cascade``."""
    return source.removesuffix(".py").replace("/", ".")


def not_compiled(root: Path = ROOT) -> list[str]:
    """The listed modules with no built extension next to their source."""
    suffixes = importlib.machinery.EXTENSION_SUFFIXES
    listing: dict[Path, set[str]] = {}
    missing: list[str] = []
    for src in compiled_sources(root):
        path = root / src
        names = listing.get(path.parent)
        if names is None:
            names = listing[path.parent] = set(os.listdir(path.parent))
        if not any(path.stem + sfx in names for sfx in suffixes):
            missing.append(module_name(src))
    return missing


def is_compiled(module: ModuleType) -> bool:
    """True when ``module`` was loaded from a built extension, not from its source."""
    origin = getattr(module, "__file__", None) or ""
    return origin.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))


class _SourceFinder:
    """Meta-path finder that loads the listed modules from their ``.py`` source."""

    def __init__(self, names: frozenset[str]) -> None:
        self._names = names

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> ModuleSpec | None:
        del target
        if fullname not in self._names or not path:
            return None
        leaf = fullname.rpartition(".")[2] + ".py"
        for entry in path:
            src = Path(entry) / leaf
            if src.is_file():
                return importlib.util.spec_from_file_location(fullname, src)
        return None


def select(root: Path = ROOT) -> bool:
    """Decide once per process whether the compiled modules run; True when they do.

    Must run before any listed module is imported (``autopilot`` and ``sim`` call it)."""
    global _selected
    if _selected is not None:
        return _selected
    compiled = not pure_requested()
    if compiled:
        missing = not_compiled(root)
        if missing:
            compiled = False
            shown = ", ".join(missing[:3]) + (", ..." if len(missing) > 3 else "")
            unavailable(f"mypyc ({len(missing)} modules)", f"not built: {shown}")
    if not compiled:
        names = frozenset(module_name(s) for s in compiled_sources(root))
        sys.meta_path.insert(0, _SourceFinder(names))
    _selected = compiled
    return compiled
