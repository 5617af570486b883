"""What the commander hands back: command outcomes and messages for the runner to send."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

# MAV_SEVERITY
SEV_EMERGENCY: Final = 0
SEV_CRITICAL: Final = 2
SEV_ERROR: Final = 3
SEV_WARNING: Final = 4
SEV_NOTICE: Final = 5
SEV_INFO: Final = 6

# MAV_RESULT
ACCEPTED: Final = 0
TEMPORARILY_REJECTED: Final = 1
DENIED: Final = 2
UNSUPPORTED: Final = 3
FAILED: Final = 4


@dataclass(frozen=True, slots=True)
class CommandOutcome:
    """The COMMAND_ACK result, and an optional STATUSTEXT saying why (sent by the runner)."""

    result: int
    text: str | None = None
    severity: int = SEV_INFO


@dataclass(frozen=True, slots=True)
class StatusText:
    """A STATUSTEXT the vehicle announces on its own (mode fallbacks, landing, disarm)."""

    severity: int
    text: str


@dataclass(frozen=True, slots=True)
class ItemReached:
    """MISSION_ITEM_REACHED for mission item ``seq``."""

    seq: int


@dataclass(frozen=True, slots=True)
class PayloadCommand:
    """A camera or gimbal mission item reached: the vehicle hands it to its payload."""

    seq: int
    command: int
    params: tuple[float, float, float, float, float, float, float]


Outbound = StatusText | ItemReached | PayloadCommand
