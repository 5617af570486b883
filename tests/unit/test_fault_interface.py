"""The stack's INJECT_FAILURE handler against a fake FaultSink: PX4's answers, and what the
simulator is told (nothing at all while SYS_FAILURE_EN = 0 or for parameters naming no failure)."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.commander.failure_injection import FailureInjector, decode
from autopilot.mavlink.events import CommandRequest
from autopilot.msg.commander_events import (
    ACCEPTED,
    DENIED,
    SEV_CRITICAL,
    SEV_INFO,
    UNSUPPORTED,
)
from autopilot.msg.fault import (
    FAILURE_TYPE_INTERMITTENT,
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_OK,
    FAILURE_TYPE_WRONG,
    FAILURE_UNIT_SENSOR_GPS,
    FAILURE_UNIT_SENSOR_OPTICAL_FLOW,
    FAILURE_UNIT_SYSTEM_MOTOR,
    FaultCommand,
    FaultSink,
)
from autopilot.params.registry import ParamStore, default_store

NAN = math.nan


class FakeSink:
    """Records every failure it is handed and answers ``can``."""

    def __init__(self, can: bool = True) -> None:
        self.can = can
        self.calls: list[FaultCommand] = []

    def inject(self, unit: int, failure_type: int, instance: int) -> bool:
        self.calls.append(FaultCommand(unit, failure_type, instance))
        return self.can


def _params(enabled: bool) -> ParamStore:
    p = default_store()
    p.set("SYS_FAILURE_EN", 1 if enabled else 0)
    return p


def _req(p1: float, p2: float, p3: float = 0.0) -> CommandRequest:
    return CommandRequest(420, (p1, p2, p3, NAN, NAN, NAN, NAN), False, 0, 255, 190, 0)


def test_the_fake_is_a_fault_sink() -> None:
    sink: FaultSink = FakeSink()  # structurally a FaultSink (mypy on this file checks it)
    assert sink.inject(FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OFF, 0)


@pytest.mark.parametrize(
    ("enabled", "can", "params", "result", "reaches_sink"),
    [
        (False, True, (4, 1, 0), DENIED, None),  # SYS_FAILURE_EN = 0: the sink never hears
        (False, False, (4, 1, 0), DENIED, None),
        (True, True, (4, 1, 0), ACCEPTED, FaultCommand(4, 1, 0)),  # gps off
        (True, False, (4, 1, 0), UNSUPPORTED, FaultCommand(4, 1, 0)),  # cannot be produced
        (True, True, (4, 0, 0), ACCEPTED, FaultCommand(4, 0, 0)),  # ok clears
        (True, True, (101, 1, 3), ACCEPTED, FaultCommand(101, 1, 3)),  # motor 3 off
        (True, True, (101, 1, NAN), ACCEPTED, FaultCommand(101, 1, 0)),  # NaN instance = all
        (True, True, (4.0000001, 1.0, 0.0), ACCEPTED, FaultCommand(4, 1, 0)),  # floats round
        (True, True, (9, 1, 0), UNSUPPORTED, None),  # 9 is no FAILURE_UNIT
        (True, True, (4, 8, 0), UNSUPPORTED, None),  # 8 is no FAILURE_TYPE (0..7)
        (True, True, (4, 1, -1), UNSUPPORTED, None),  # no negative instance
        (True, True, (NAN, 1, 0), UNSUPPORTED, None),
        (True, True, (4, math.inf, 0), UNSUPPORTED, None),
        (True, True, (4, 1, 1e12), UNSUPPORTED, None),
    ],
)
def test_answer_table(
    enabled: bool,
    can: bool,
    params: tuple[float, float, float],
    result: int,
    reaches_sink: FaultCommand | None,
) -> None:
    sink = FakeSink(can)
    out = FailureInjector(_params(enabled), sink).handle(_req(*params))
    assert out.result == result
    assert sink.calls == ([] if reaches_sink is None else [reaches_sink])


def test_the_statustext_names_the_failure() -> None:
    fi = FailureInjector(_params(True), FakeSink())
    out = fi.handle(_req(FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OFF))
    assert (out.text, out.severity) == ("Failure injected: gps off", SEV_CRITICAL)
    out = fi.handle(_req(FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 3))
    assert out.text == "Failure injected: motor 3 off"
    out = fi.handle(_req(FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OK))
    assert (out.text, out.severity) == ("Failure injection: gps restored", SEV_INFO)
    no = FailureInjector(_params(True), FakeSink(can=False))
    out = no.handle(_req(FAILURE_UNIT_SENSOR_OPTICAL_FLOW, FAILURE_TYPE_WRONG))
    assert out.text == "Failure injection: optical flow wrong not simulated"
    off = FailureInjector(_params(False), FakeSink())
    assert off.handle(_req(4, 1)).text == "Failure injection disabled (SYS_FAILURE_EN = 0)"


def test_sys_failure_en_is_read_per_command() -> None:
    params = _params(False)
    sink = FakeSink()
    fi = FailureInjector(params, sink)
    assert fi.handle(_req(4, 1)).result == DENIED
    params.set("SYS_FAILURE_EN", 1)
    assert fi.handle(_req(4, 1)).result == ACCEPTED
    params.set("SYS_FAILURE_EN", 0)
    assert fi.handle(_req(4, 0)).result == DENIED
    assert sink.calls == [FaultCommand(4, 1, 0)]


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3))
def test_whatever_reaches_the_sink_is_a_mavlink_failure(p: list[float]) -> None:
    sink = FakeSink()
    out = FailureInjector(_params(True), sink).handle(_req(p[0], p[1], p[2]))
    assert out.result in (ACCEPTED, UNSUPPORTED)
    assert len(sink.calls) == (1 if out.result == ACCEPTED else 0)
    for c in sink.calls:
        assert FAILURE_TYPE_OK <= c.failure_type <= FAILURE_TYPE_INTERMITTENT
        assert c.instance >= 0
        assert decode(_req(c.unit, c.failure_type, c.instance)) == c


def test_the_stack_side_imports_no_simulator() -> None:
    code = (
        "import sys, autopilot.commander.failure_injection, autopilot.msg.fault, "
        "autopilot.estimation.estimator\n"
        "bad = sorted(m for m in sys.modules if m == 'sim' or m.startswith('sim.'))\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
