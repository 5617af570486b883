"""Build hook for the optional C accelerators; all metadata lives in pyproject.toml.

``sim._fastplant`` (the plant step), ``autopilot.estimation._ekfkernels`` (the EKF covariance
arithmetic) and ``autopilot.control._fastinner`` (attitude + rate loops + mixer) are
``optional``: without a C compiler or Python headers the build prints a warning and the
install goes on, and the Python / numpy references run instead.
"""

import sys

from setuptools import Extension, setup

# no fused multiply-add: the C plant must round exactly like the Python reference
_FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off", "-fno-fast-math"]

setup(
    ext_modules=[
        Extension(
            "sim._fastplant",
            sources=["sim/_fastplant.c"],
            extra_compile_args=_FLAGS,
            optional=True,
        ),
        Extension(
            "autopilot.estimation._ekfkernels",
            sources=["autopilot/estimation/_ekfkernels.c"],
            extra_compile_args=_FLAGS,
            optional=True,
        ),
        Extension(
            "autopilot.control._fastinner",
            sources=["autopilot/control/_fastinner.c"],
            extra_compile_args=_FLAGS,
            optional=True,
        ),
    ]
)
