"""Range checks of command targets, so a peer's bad number is refused, not flown.

PX4 reads COMMAND_INT x/y as degE7 (INT32_MAX for both = "keep"; both 0x7ff80000, a NaN
sent as an integer, is DENIED) and a NaN float parameter as "unchanged". What it does not
check this stack does, as the issue asks: a latitude outside +-90 deg, a longitude outside
+-180 deg, an infinite or absurd altitude, a target under the ground of the navigation
map, a frame that carries no global position. Each refusal raises :class:`CommandDenied`
naming the field; the dispatcher answers MAV_RESULT_DENIED with that text, and since every
handler checks before it changes anything, a refused command changes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Final

from autopilot.lib.geodesy import GeoOrigin
from autopilot.mavlink.events import CommandRequest

Vec3 = tuple[float, float, float]
GroundHeight = Callable[[float, float], float]
"""Ground height in metres up from home's ground at (north_m, east_m): the nav map's terrain."""

INT32_MAX_F: Final = 2147483647.0  # COMMAND_INT x/y "use current position"
NAN_AS_INT = float(0x7FF80000)  # a float NaN's bits sent in an int32 field (PX4 denies it)
LAT_MAX_DEG: Final = 90.0
LON_MAX_DEG: Final = 180.0
ALT_MAX_ABOVE_HOME_M: Final = 10_000.0
"""The highest altitude a target may have above home's ground: GF_MAX_VER_DIST's own maximum."""

# MAV_FRAME values that carry a global position, and what their z is measured from
FRAME_GLOBAL: Final = 0
FRAME_GLOBAL_RELATIVE_ALT: Final = 3
FRAME_GLOBAL_INT: Final = 5
FRAME_GLOBAL_RELATIVE_ALT_INT: Final = 6
FRAME_GLOBAL_TERRAIN_ALT: Final = 10
FRAME_GLOBAL_TERRAIN_ALT_INT: Final = 11
AMSL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
RELATIVE_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT})
TERRAIN_FRAMES = frozenset({FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT})
GLOBAL_FRAMES = AMSL_FRAMES | RELATIVE_FRAMES | TERRAIN_FRAMES


def flat_ground(n_m: float, e_m: float) -> float:
    """The ground when no map is attached: level with home's."""
    return 0.0


class CommandDenied(Exception):
    """A command parameter out of range; ``text`` is the STATUSTEXT naming the field."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text


def check_frame(req: CommandRequest, what: str) -> None:
    """A COMMAND_INT carrying a position must say it is global (degE7 x/y)."""
    if req.is_int and req.frame not in GLOBAL_FRAMES:
        raise CommandDenied(f"{what} denied: frame {req.frame} unsupported")


def _fmt(v: float) -> str:
    return f"{v:.7g}"


def given_lat_lon(req: CommandRequest, what: str) -> tuple[float, float] | None:
    """Latitude and longitude in degrees from params 5/6, or None for "keep the current".

    COMMAND_LONG: NaN in either = keep (PX4 uses the point only when both are finite); an
    infinity is refused. COMMAND_INT: INT32_MAX or 0/0 = keep (MAVLink's and MAVSDK's
    "current position"), a NaN's bit pattern in both is refused as PX4 does.
    """
    x, y = req.params[4], req.params[5]
    if req.is_int:
        if x == NAN_AS_INT and y == NAN_AS_INT:
            raise CommandDenied(f"{what} denied: latitude/longitude NaN sent as int")
        if not (math.isfinite(x) and math.isfinite(y)):
            raise CommandDenied(f"{what} denied: latitude/longitude invalid")
        if x >= INT32_MAX_F or y >= INT32_MAX_F or (x == 0.0 and y == 0.0):
            return None
        lat, lon = x * 1e-7, y * 1e-7
    else:
        if math.isnan(x) or math.isnan(y):
            return None
        lat, lon = x, y
    if not (math.isfinite(lat) and abs(lat) <= LAT_MAX_DEG):
        raise CommandDenied(f"{what} denied: latitude {_fmt(lat)} out of range")
    if not (math.isfinite(lon) and abs(lon) <= LON_MAX_DEG):
        raise CommandDenied(f"{what} denied: longitude {_fmt(lon)} out of range")
    return lat, lon


def target_down_m(
    req: CommandRequest,
    n_m: float,
    e_m: float,
    origin: GeoOrigin,
    home_down_m: float,
    ground: GroundHeight,
    what: str,
    *,
    honour_frame: bool = True,
    refuse_underground: bool = True,
) -> float | None:
    """The NED down of the target altitude in param 7, or None when it is NaN (keep).

    COMMAND_LONG and the AMSL frames read z above mean sea level, the relative frames above
    home, the terrain frames above the map's ground at the target. ``honour_frame=False``
    reads z as AMSL whatever the frame (PX4's orbit). Refused: an infinity, a target more
    than ALT_MAX_ABOVE_HOME_M above home's ground, a target under the ground (unless
    ``refuse_underground`` is False: PX4's takeoff raises a low altitude instead).
    """
    z = req.params[6]
    if math.isnan(z):
        return None
    if not math.isfinite(z):
        raise CommandDenied(f"{what} denied: altitude {_fmt(z)} invalid")
    frame = req.frame if req.is_int and honour_frame else FRAME_GLOBAL
    ground_up_m = ground(n_m, e_m)
    if frame in RELATIVE_FRAMES:
        down = home_down_m - z
    elif frame in TERRAIN_FRAMES:
        down = -(ground_up_m + z)
    else:
        down = origin.alt_m - z
    if -down > ALT_MAX_ABOVE_HOME_M:
        raise CommandDenied(f"{what} denied: altitude {_fmt(z)} m too high")
    if refuse_underground:
        check_above_ground(down, ground_up_m, what)
    return down


def check_above_ground(down_m: float, ground_up_m: float, what: str) -> None:
    """Refuse a target under the ground (``ground_up_m`` up from home's ground there)."""
    depth_m = down_m + ground_up_m
    if depth_m > 1e-6:
        raise CommandDenied(f"{what} denied: altitude {depth_m:.1f} m below ground")


def capped_speed(speed_m_s: float, max_m_s: float) -> float:
    """|speed| limited to ``max_m_s`` with its sign kept, as PX4's orbit sanitises."""
    return math.copysign(min(abs(speed_m_s), max_m_s), speed_m_s)
