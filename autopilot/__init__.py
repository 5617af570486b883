"""hexsitl's flight stack: clock, parameters, estimator, commander, missions, control, MAVLink."""

from autopilot.lib.accelerators import select as _select_accelerators

__version__ = "0.1.0"

_select_accelerators()  # before any compiled module is imported: compiled or all interpreted
