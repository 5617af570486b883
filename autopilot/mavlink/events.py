"""What a link endpoint tells the vehicle: frozen dataclasses, one per kind of request.

The endpoint handles the protocol itself (retries, ACK of transfers, parameters, message
intervals); the vehicle sees only these events and answers commands with ``ack_command``.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.mavlink.codec import MAVLinkMessage
from autopilot.msg.mission_item import MissionItem


@dataclass(frozen=True, slots=True)
class CommandRequest:
    """COMMAND_LONG or COMMAND_INT. For COMMAND_INT ``params[4]``/``params[5]`` hold x, y
    (degE7 for global frames, stored as float) and ``params[6]`` holds z."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    is_int: bool
    frame: int
    source_system: int
    source_component: int
    confirmation: int


@dataclass(frozen=True, slots=True)
class MissionStored:
    """An upload completed, passed validation and the final ACK ACCEPTED was sent."""

    mission_type: int
    items: tuple[MissionItem, ...]


@dataclass(frozen=True, slots=True)
class MissionCleared:
    mission_type: int


@dataclass(frozen=True, slots=True)
class MissionSetCurrent:
    """MISSION_SET_CURRENT in range; the vehicle answers with MISSION_CURRENT telemetry."""

    seq: int


@dataclass(frozen=True, slots=True)
class VehicleMessage:
    """A decoded message the vehicle consumes itself (setpoints, MANUAL_CONTROL)."""

    msg: MAVLinkMessage


@dataclass(frozen=True, slots=True)
class ParamChanged:
    name: str
    value: float


@dataclass(frozen=True, slots=True)
class PeerHeartbeat:
    """A HEARTBEAT from a peer, for data-link-loss detection."""

    system: int
    component: int
    type: int


Event = (
    CommandRequest
    | MissionStored
    | MissionCleared
    | MissionSetCurrent
    | VehicleMessage
    | ParamChanged
    | PeerHeartbeat
)
