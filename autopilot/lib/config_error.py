"""The one error type every ``hexsitl`` sub-command raises for bad input.

Kept apart from ``autopilot.sitl.cli`` so that tool modules (plan, report, tune, ...) can raise
it without importing the command line itself; ``hexsitl`` prints its message (which names
the argument or field) on one line and exits with status 2.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """A command-line or config problem; its message names the field."""
