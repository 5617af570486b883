"""Pure physics of the simulated hexacopter: plant, motors, battery, ground, sensors.

Nothing here imports from ``autopilot``; step functions take state, inputs, parameters and
a time step and return new state. Randomness comes from a ``numpy.random.Generator``.
"""

from autopilot.lib.accelerators import select as _select_accelerators

_select_accelerators()  # before any compiled module of sim is imported (see that module)
