"""What the commander hands back: command outcomes and messages for the runner to send."""

from __future__ import annotations

from dataclasses import dataclass

# MAV_SEVERITY
SEV_EMERGENCY = 0
SEV_CRITICAL = 2
SEV_ERROR = 3
SEV_WARNING = 4
SEV_NOTICE = 5
SEV_INFO = 6

# MAV_RESULT
ACCEPTED = 0
TEMPORARILY_REJECTED = 1
DENIED = 2
UNSUPPORTED = 3
FAILED = 4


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
