"""What vehicle to start: one frozen description shared by the process and in-process paths.

Both paths turn a :class:`VehicleSpec` into the same ``hexsitl run`` arguments, so an
in-process vehicle is built by the very code (and the same validation) as the process.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the plugin imports this module in every pytest run: keep it light
    from autopilot.sitl.sim_events import SimEvent

__all__ = ["MAX_SPEED", "Speedup", "VehicleSpec"]

MAX_SPEED = "max"
"""``speedup=MAX_SPEED``: lockstep, as fast as the CPU allows."""
Speedup = float | str
DEFAULT_SPEEDUP = 10.0
"""Fast, yet slow enough for MAVSDK's wall-clock timeouts (its 3 s heartbeat timeout and
command retries): the integration suite's choice. Use MAX_SPEED with pymavlink."""


def _speedup_arg(s: Speedup) -> str:
    if s == MAX_SPEED:
        return MAX_SPEED
    if isinstance(s, str):
        try:
            s = float(s)
        except ValueError:
            raise ValueError(f"speedup: {s!r} is neither a number nor 'max'") from None
    if not s > 0:
        raise ValueError(f"speedup: {s:g} must be > 0")
    return f"{s:g}"


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle: its world, seed, pace and configuration (paths are the user's files).

    ``params`` are applied after ``params_file`` and the vehicle file's ``[params]`` (the
    last word is the test's); ``events`` happen at their sim times (``hexsitl run --events``
    for a process); ``extra_args`` are further ``hexsitl run`` flags, verbatim."""

    scenario: str | Path | None = None
    """A shipped scenario's name (open_field, urban, fire_survey) or a TOML file; None:
    PX4 SITL's default world."""
    seed: int = 1
    speedup: Speedup = DEFAULT_SPEEDUP
    params: Mapping[str, float] = field(default_factory=dict)
    params_file: Path | None = None
    vehicle_file: Path | None = None
    mission: Path | None = None
    """A QGC .plan preloaded into the vehicle."""
    instance: int = 0
    """PX4's instance number: sysid 1 + instance."""
    events: tuple[SimEvent, ...] = ()
    extra_args: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _speedup_arg(self.speedup)
        if self.seed < 0:
            raise ValueError(f"seed: {self.seed} must be >= 0")

    def with_(self, **changes: object) -> VehicleSpec:
        """A copy with some fields changed (``spec.with_(seed=2)``)."""
        return replace(self, **changes)  # type: ignore[arg-type]

    @property
    def speedup_factor(self) -> float | None:
        """The speed-up as a number; None for MAX_SPEED."""
        arg = _speedup_arg(self.speedup)
        return None if arg == MAX_SPEED else float(arg)

    def run_args(self, work_dir: Path) -> list[str]:
        """The ``hexsitl run`` flags of this spec but the ports, the log directory and
        ``extra_args`` (which go last, to override); a params file is written into
        ``work_dir`` when ``params`` is given."""
        args = ["--speedup", _speedup_arg(self.speedup), "--seed", str(self.seed)]
        if self.instance:
            args += ["--instance", str(self.instance)]
        if self.scenario is not None:
            args += ["--scenario", str(self.scenario)]
        if self.vehicle_file is not None:
            args += ["--vehicle", str(self.vehicle_file)]
        params_path = self._params_path(work_dir)
        if params_path is not None:
            args += ["--params", str(params_path)]
        if self.mission is not None:
            args += ["--mission", str(self.mission)]
        if self.events:
            from autopilot.harness.events_file import write_events

            path = work_dir / "events.toml"
            write_events(path, self.events)
            args += ["--events", str(path)]
        return args

    def _params_path(self, work_dir: Path) -> Path | None:
        if not self.params:
            return self.params_file
        from autopilot.params.registry import default_store

        lines: list[str] = []
        if self.params_file is not None:  # its values first, as NAME VALUE lines
            ref = default_store()
            store = default_store()
            store.load_file(self.params_file)
            lines += [f"{n} {store.get(n)!r}" for n in store.names() if store.get(n) != ref.get(n)]
        lines += [f"{n} {float(v)!r}" for n, v in self.params.items()]
        work_dir.mkdir(parents=True, exist_ok=True)
        path = work_dir / "params.txt"
        path.write_text("\n".join(lines) + "\n")
        return path
