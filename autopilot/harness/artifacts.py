"""The files a vehicle's run leaves, by name, for a test to read or a failure to show."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["Artifacts"]


@dataclass(frozen=True, slots=True)
class Artifacts:
    """Where a run's logs are (``hexsitl run --log-dir``); files may not exist yet: the
    flight log, run.json and the detections are written when the vehicle stops."""

    log_dir: Path
    console: Path | None = None
    """The process's stdout and stderr (None in-process)."""

    @property
    def tlog(self) -> Path:
        """Every MAVLink frame in and out, sim-time stamped (MAVProxy/QGC .tlog)."""
        return self.log_dir / "flight.tlog"

    @property
    def flight_log(self) -> Path:
        """Truth, estimate, setpoints and actuators at the outer-loop rate (npz)."""
        return self.log_dir / "flight_log.npz"

    @property
    def flight_log_csv(self) -> Path:
        return self.log_dir / "flight_log.csv"

    @property
    def run_json(self) -> Path:
        return self.log_dir / "run.json"

    @property
    def report(self) -> Path:
        """The flight report's page, once :meth:`write_report` (or ``hexsitl report``) ran."""
        return self.log_dir / "report" / "report.html"

    def write_report(self, *, animation: str = "none", hdop: bool = False) -> Path:
        """Draw the flight report (``hexsitl report``) from the stopped run's logs; the
        fast settings by default (no animation, no HDOP underlay)."""
        from autopilot.tools.report import write_report

        return write_report(self.log_dir, animation=animation, hdop=hdop)

    def existing(self) -> dict[str, Path]:
        """name -> path of the artifacts that exist now."""
        named = {
            "tlog": self.tlog,
            "flight_log": self.flight_log,
            "run_json": self.run_json,
            "report": self.report,
        }
        if self.console is not None:
            named["console"] = self.console
        return {k: p for k, p in named.items() if p.exists()}
