"""Whether the optional C accelerators must be there, and how their absence is reported.

The C kernels are optional for a user's install (no compiler: the Python reference runs,
with one warning line on stderr). In CI, ``HEXSITL_REQUIRE_ACCEL=1`` turns a missing build
or a failed layout probe into an ImportError at import time, so a divergence between the C
and the Python can never hide behind a silently disabled accelerator or a skipped test.
"""

from __future__ import annotations

import os
import sys

REQUIRE_ENV = "HEXSITL_REQUIRE_ACCEL"
_warned = False


def required() -> bool:
    """True when every accelerator must load (``HEXSITL_REQUIRE_ACCEL=1``, set by CI)."""
    return os.environ.get(REQUIRE_ENV) == "1"


class AcceleratorMissing(ImportError):
    """An accelerator is required but not built, or its probe disagrees with the Python."""


def unavailable(name: str, reason: str) -> None:
    """Report that accelerator ``name`` will not run: raise when required, else one line.

    Only the first missing accelerator of a process prints (one warning line per install),
    and the line says how to make it fatal."""
    global _warned
    if required():
        raise AcceleratorMissing(f"hexsitl: C accelerator {name} unavailable: {reason}")
    if not _warned:
        _warned = True
        print(
            f"hexsitl: warning: C accelerator {name} unavailable ({reason}); running the "
            f"pure-Python path (set {REQUIRE_ENV}=1 to make this an error)",
            file=sys.stderr,
        )
