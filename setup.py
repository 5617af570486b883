"""Build hook: the flight stack and the hot simulator modules compiled with mypyc, and the
EKF's C kernels; all metadata lives in pyproject.toml.

The module list is ``autopilot/lib/accel_modules.py`` (the accelerator switch checks the same
list at run time). Everything is optional: without a C compiler (or with
``HEXSITL_PURE_PYTHON=1`` at build time) nothing is compiled and the same sources run
interpreted, with one warning line at start-up. Modules are compiled one extension each
(``separate=True``) so setuptools can build them in parallel (``[build_ext] parallel`` in
setup.cfg).
"""

import os
import runpy
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
# no fused multiply-add: compiled arithmetic must round exactly like the interpreter's
_FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off", "-fno-fast-math"]
# mypyc's C at -O1 and without debug information compiles in half the time of -O2 -g and
# runs within ~2 % of it (measured in-process); the per-tick modules get -O2 regardless
_COLD_FLAGS = [] if sys.platform == "win32" else ["-O1", "-g0", "-ffp-contract=off", "-fno-fast-math"]
_HOT_FLAGS = [] if sys.platform == "win32" else ["-O2", "-g0", "-ffp-contract=off", "-fno-fast-math"]


_LISTS = runpy.run_path(str(ROOT / "autopilot" / "lib" / "accel_modules.py"))


def _sources() -> list[str]:
    lists = _LISTS
    out: set[str] = set(lists["COMPILED_FILES"])
    for pkg in lists["COMPILED_PACKAGES"]:
        out.update(p.relative_to(ROOT).as_posix() for p in (ROOT / pkg).glob("*.py"))
    out.difference_update(lists["EXCLUDED"])
    return sorted(p for p in out if not p.endswith("__init__.py"))


class _OptionalBuildExt(build_ext):
    """build_ext that warns and goes on when a module does not compile (no compiler).

    The mypyc extensions are generated here, when a build really runs: pip also executes
    setup.py to read metadata and build requirements, and mypyc's type check and C
    generation (~15 s) would run each time. Extensions build on every core."""

    def finalize_options(self) -> None:
        building = not METADATA_ONLY and self.distribution.ext_modules == KERNELS
        if building:  # once, when a build is being set up
            self.distribution.ext_modules = [*KERNELS, *_mypyc_extensions()]
        super().finalize_options()
        if not self.parallel:
            self.parallel = os.cpu_count() or 1

    def run(self) -> None:
        try:
            super().run()
        except Exception as exc:  # any build failure leaves pure Python
            print(f"hexsitl: warning: compiled modules not built ({exc})", file=sys.stderr)

    def build_extension(self, ext: Extension) -> None:
        try:
            super().build_extension(ext)
        except Exception as exc:
            print(f"hexsitl: warning: {ext.name} not compiled ({exc})", file=sys.stderr)


METADATA_ONLY = bool({"egg_info", "dist_info", "sdist"} & set(sys.argv[1:]))
"""pip runs setup.py for build requirements and metadata too: mypyc is not needed then."""

KERNELS = [
    Extension(
        "autopilot.estimation._ekfkernels",
        sources=["autopilot/estimation/_ekfkernels.c"],
        extra_compile_args=_FLAGS,
        optional=True,
    )
]
"""The C kernels: declared up front, so setuptools knows the package has extensions."""


def _mypyc_extensions() -> list[Extension]:
    if os.environ.get("HEXSITL_PURE_PYTHON") == "1":
        return []
    try:
        from mypyc.build import mypycify
    except ImportError as exc:
        print(f"hexsitl: warning: mypyc missing ({exc}); building pure Python", file=sys.stderr)
        return []
    print("hexsitl: compiling the flight stack with mypyc", file=sys.stderr)
    mods = mypycify(
        # no incremental cache: mypyc (2.4, separate=True) then loses attribute layouts of
        # classes of other modules and crashes; unchanged C files are not recompiled anyway
        ["--config-file", str(ROOT / "pyproject.toml"), "--cache-dir", os.devnull, *_sources()],
        opt_level="1",
        debug_level="0",
        separate=True,
    )
    hot = {f[: -len(".py")].replace("/", ".") for f in _LISTS["HOT_FILES"]}
    for m in mods:
        module = m.name.removesuffix("__mypyc")
        flags = _HOT_FLAGS if module in hot else _COLD_FLAGS
        m.extra_compile_args = [*m.extra_compile_args, *flags]
    return list(mods)


setup(ext_modules=list(KERNELS), cmdclass={"build_ext": _OptionalBuildExt})
