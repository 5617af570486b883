"""How a test's pytest subprocess gets the hexsitl plugin: from the installed entry point
when this checkout is what is installed, else with ``-p`` (an editable install made from
another checkout, or none). Passing ``-p`` as well as the entry point would register the
module twice."""

from __future__ import annotations

import os
from importlib.metadata import entry_points
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PLUGIN_MODULE = "autopilot.harness.pytest_plugin"


def entry_point_installed() -> bool:
    return any(
        ep.name == "hexsitl" and ep.value == PLUGIN_MODULE for ep in entry_points(group="pytest11")
    )


def plugin_args() -> list[str]:
    return [] if entry_point_installed() else ["-p", PLUGIN_MODULE]


def env_with_repo() -> dict[str, str]:
    """os.environ with this checkout first on PYTHONPATH, as an absolute path."""
    env = dict(os.environ)
    old = env.get("PYTHONPATH", "")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *[p for p in old.split(os.pathsep) if p]])
    return env
