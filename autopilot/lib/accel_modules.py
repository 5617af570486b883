"""Which modules the build compiles with mypyc, and the C kernels: one list for setup.py and
for the accelerator switch (``autopilot.lib.accelerators``), so CI can prove each is built.

Read by setup.py with ``runpy`` (no package import at build time), so it imports nothing.
Whole packages are listed by directory; ``EXCLUDED`` names the files of those packages that
stay interpreted (the accelerator switch itself, which must run before it can check).
"""

from __future__ import annotations

COMPILED_PACKAGES: tuple[str, ...] = (
    "autopilot/msg",
    "autopilot/lib",
    "autopilot/params",
    "autopilot/estimation",
    "autopilot/control",
    "autopilot/commander",
    "autopilot/navigation",
    "autopilot/payload",
    "autopilot/mavlink/telemetry",
)
"""Every ``*.py`` but ``__init__.py`` in these directories is compiled."""

COMPILED_FILES: tuple[str, ...] = (
    "autopilot/mavlink/codec.py",
    "autopilot/mavlink/endpoint.py",
    "autopilot/mavlink/telemetry_scheduler.py",
    "autopilot/sitl/flight_log.py",
    "autopilot/sitl/payload_sim.py",
    "autopilot/sitl/telemetry_adapter.py",
    "autopilot/sitl/truth_override.py",
    "autopilot/sitl/vehicle.py",
    "sim/battery.py",
    "sim/battery_monitor.py",
    "sim/esc_telemetry.py",
    "sim/collision.py",
    "sim/gimbal.py",
    "sim/gnss_receiver.py",
    "sim/ground.py",
    "sim/plant.py",
    "sim/rigid_body.py",
    "sim/rotors.py",
    "sim/sensors.py",
    "sim/vehicle_params.py",
    "sim/wind.py",
    "sim/world.py",
)
"""The hot parts of ``sim`` (called every tick; ``world`` also because its World extends the
compiled ObstacleField), the vehicle's per-tick path (``vehicle``: the composition root's
``tick``/outer loop, with the flight log and payload devices it calls at 50 Hz;
``truth_override`` so the vehicle's ``NavEstimator | TruthOverride`` calls dispatch natively
instead of by name), the runner's per-tick telemetry view, and the link's per-tick path
(endpoint ``outgoing``, its stream scheduler, the frame encoder)."""

HOT_FILES: tuple[str, ...] = (
    "autopilot/control/attitude_control.py",
    "autopilot/control/cascade.py",
    "autopilot/control/mixer.py",
    "autopilot/control/rate_control.py",
    "autopilot/estimation/ekf.py",
    "autopilot/estimation/ekf_imu.py",
    "autopilot/estimation/ekf_quat.py",
    "autopilot/estimation/estimator.py",
    "autopilot/mavlink/endpoint.py",
    "sim/ground.py",
    "sim/plant.py",
    "sim/rigid_body.py",
    "sim/rotors.py",
    "sim/collision.py",
    "sim/gnss_receiver.py",
    "sim/sensors.py",
    "autopilot/sitl/vehicle.py",
)
"""Of the compiled modules, those whose code runs on every 250 Hz tick: built at -O2, the
rest at -O1 (half the compile time, ~2 % slower; setup.py)."""

EXCLUDED: tuple[str, ...] = (
    "autopilot/lib/accelerators.py",
    "autopilot/lib/accel_modules.py",
)

C_KERNELS: tuple[str, ...] = ("autopilot.estimation._ekfkernels",)
"""Hand-written C kernels (each the one implementation of its numeric kernel, with a numpy
reference test)."""
