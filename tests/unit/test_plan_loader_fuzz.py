"""The .plan loaders either return a plan or raise their one error type naming the field.

Hypothesis mutates one value of a valid plan (any depth: a string param, items not a list,
a non-numeric frame, NaN/Infinity, a huge integer, a deleted key) or feeds raw bytes; the
vehicle's loader must name the file and the JSON path of the field it refused, and the
ground scripts' own reader must raise only PlanFileError.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from autopilot.msg.mission_item import MissionItem
from autopilot.sitl.qgc_plan import PlanError, load_plan, plan_document
from gcs_scripts.plan_file import PlanFileError
from gcs_scripts.plan_file import load_plan as gcs_load_plan

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=8) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)


def _base_doc() -> dict[str, Any]:
    wp = [
        MissionItem(0, 3, 22, 1, 1, 0.0, 0.0, 0.0, math.nan, 450000000, 76000000, 10.0, 0),
        MissionItem(1, 3, 16, 0, 1, 0.0, 1.0, 0.0, math.nan, 450010000, 76010000, 10.0, 0),
    ]
    fence = [
        MissionItem(i, 0, 5001, 0, 1, 4.0, 0, 0, 0, 450000000 + d, 76000000 + e, 0.0, 1)
        for i, (d, e) in enumerate([(-50000, -50000), (50000, -50000), (50000, 50000),
                                    (-50000, 50000)])
    ]  # fmt: skip
    fence.append(MissionItem(4, 0, 5004, 0, 1, 20.0, 0, 0, 0, 450040000, 76040000, 0.0, 1))
    rally = [MissionItem(0, 3, 5100, 0, 1, 0, 0, 0, 0, 450003000, 76003000, 30.0, 2)]
    doc = plan_document(tuple(wp), (45.0, 7.6, 250.0), tuple(fence), tuple(rally))
    survey_wp = copy.deepcopy(doc["mission"]["items"][1])
    doc["mission"]["items"].append({
        "type": "ComplexItem",
        "complexItemType": "survey",
        "TransectStyleComplexItem": {"Items": [survey_wp, copy.deepcopy(survey_wp)]},
    })  # fmt: skip
    return doc


BASE = _base_doc()


def _paths(v: Any, prefix: tuple[str | int, ...] = ()) -> list[tuple[str | int, ...]]:
    out = [prefix] if prefix else []
    if isinstance(v, dict):
        for k, sub in v.items():
            out.extend(_paths(sub, (*prefix, k)))
    elif isinstance(v, list):
        for i, sub in enumerate(v):
            out.extend(_paths(sub, (*prefix, i)))
    return out


PATHS = _paths(BASE)


def _dotted(path: tuple[str | int, ...]) -> str:
    text = ""
    for p in path:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else p)
    return text


def _mutate(doc: dict[str, Any], path: tuple[str | int, ...], value: Any, delete: bool) -> None:
    parent: Any = doc
    for p in path[:-1]:
        parent = parent[p]
    if delete:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value


def _write(data: bytes) -> Path:
    f = tempfile.NamedTemporaryFile(suffix=".plan", delete=False)  # noqa: SIM115
    with f:
        f.write(data)
    return Path(f.name)


def _check_result(plans: dict[int, tuple[MissionItem, ...]]) -> None:
    for items in plans.values():
        for seq, it in enumerate(items):
            assert it.seq == seq
            assert -900_000_000 <= it.x <= 900_000_000 or it.frame not in (0, 3)
            assert abs(it.x) <= 2**31 - 1 and abs(it.y) <= 2**31 - 1
            assert math.isfinite(it.z)


def _field_of(msg: str, path: Path) -> str:
    assert msg.startswith(f"{path}: "), msg
    return msg[len(f"{path}: ") :].split(": ")[0]


@FUZZ
@given(
    st.sampled_from(PATHS),
    JSON_VALUES,
    st.booleans(),
)
def test_one_mutated_field_is_loaded_or_named(
    path: tuple[str | int, ...], value: Any, delete: bool
) -> None:
    doc = copy.deepcopy(BASE)
    _mutate(doc, path, value, delete)
    f = _write(json.dumps(doc).encode())
    try:
        try:
            plans = load_plan(f)
        except PlanError as exc:
            field = _field_of(str(exc), f)
            where = _dotted(path)
            # the refused field is the mutated one, an ancestor (its container), or inside it
            assert where.startswith(field) or field.startswith(where), (field, where)
            assert "\n" not in str(exc)
        else:
            _check_result(plans)
        try:
            gcs_load_plan(f)
        except PlanFileError as exc:
            assert str(exc).startswith(str(f))
    finally:
        f.unlink()


@FUZZ
@given(st.binary(max_size=400))
def test_raw_bytes_are_loaded_or_refused_naming_the_file(data: bytes) -> None:
    f = _write(data)
    try:
        with pytest.raises(PlanError) as exc:
            load_plan(f)
        assert str(exc.value).startswith(f"{f}: ") and "\n" not in str(exc.value)
        with pytest.raises(PlanFileError):
            gcs_load_plan(f)
    finally:
        f.unlink()


@FUZZ
@given(st.integers(min_value=0, max_value=2000), st.binary(min_size=1, max_size=8))
def test_a_damaged_valid_file_is_loaded_or_refused(cut: int, junk: bytes) -> None:
    text = json.dumps(BASE).encode()
    f = _write(text[:cut] + junk + text[cut + len(junk) :])
    try:
        try:
            _check_result(load_plan(f))
        except PlanError as exc:
            assert str(exc).startswith(f"{f}: ")
        with contextlib.suppress(PlanFileError):  # the one error type: anything else fails
            gcs_load_plan(f)
    finally:
        f.unlink()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["mission"]["items"][1]["params"].__setitem__(4, "abc"),
         "mission.items[1].params[4]: expected a number, got 'abc'"),
        (lambda d: d["mission"].__setitem__("items", {"a": 1}),
         "mission.items: expected a list, got {'a': 1}"),
        (lambda d: d["mission"]["items"][0].__setitem__("frame", "three"),
         "mission.items[0].frame: expected a number, got 'three'"),
        (lambda d: d["mission"]["items"][0].__setitem__("frame", 3.5),
         "mission.items[0].frame: expected an integer in 0..255, got 3.5"),
        (lambda d: d["mission"]["items"][2]["TransectStyleComplexItem"]["Items"][1]["params"]
         .__setitem__(5, 500.0),
         "mission.items[2].TransectStyleComplexItem.Items[1].params[5]: expected a number in"
         " -180..180, got 500.0"),
        (lambda d: d["mission"]["items"][1].pop("command"), "mission.items[1].command: missing"),
        (lambda d: d["geoFence"]["polygons"][0]["polygon"].__setitem__(1, [45.0]),
         "geoFence.polygons[0].polygon[1]: expected [lat, lon], got [45.0]"),
        (lambda d: d["rallyPoints"]["points"][0].__setitem__(2, None),
         "rallyPoints.points[0][2]: expected a number, got None"),
        (lambda d: d.__setitem__("fileType", "Mission"), "fileType: must be 'Plan', got 'Mission'"),
    ],
)  # fmt: skip
def test_error_messages_name_the_field(tmp_path: Path, edit: Any, message: str) -> None:
    doc = copy.deepcopy(BASE)
    edit(doc)
    f = tmp_path / "mission.plan"
    f.write_text(json.dumps(doc))
    with pytest.raises(PlanError) as exc:
        load_plan(f)
    assert str(exc.value) == f"{f}: {message}"


def test_a_top_level_list_and_binary_junk(tmp_path: Path) -> None:
    f = tmp_path / "m.plan"
    f.write_text("[1, 2]")
    with pytest.raises(PlanError, match=r"m\.plan: top level: expected an object, got \[1, 2\]"):
        load_plan(f)
    f.write_bytes(b"\x00\xff\xfe")
    with pytest.raises(PlanError, match=r"m\.plan: not a text file \(invalid UTF-8\)"):
        load_plan(f)


def test_the_base_plan_loads_whole() -> None:
    f = _write(json.dumps(BASE).encode())
    try:
        plans = load_plan(f)
    finally:
        f.unlink()
    # 2 simple + 2 survey waypoints; 4 polygon vertices + 1 circle; 1 rally point
    assert [len(plans[t]) for t in (0, 1, 2)] == [4, 5, 1]
    assert plans[0][1].x == 450010000 and plans[1][4].param1 == 20.0


@pytest.fixture(scope="module")
def vehicle() -> Any:
    from autopilot.lib.geodesy import GeoOrigin
    from autopilot.sitl.vehicle import Vehicle, VehicleConfig

    v = Vehicle(VehicleConfig(links=1, home=GeoOrigin(45.0, 7.6, 250.0)))
    f = _write(json.dumps(BASE).encode())
    try:
        v.preload_plan(f)  # the unmutated plan passes every check of the vehicle
    finally:
        f.unlink()
    assert [len(v.missions.get(t)) for t in (0, 1, 2)] == [4, 5, 1]
    return v


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(PATHS), JSON_VALUES, st.booleans())
def test_preloading_a_mutated_plan_stores_it_or_raises_plan_error(
    vehicle: Any, path: tuple[str | int, ...], value: Any, delete: bool
) -> None:
    """``--mission``: past the loader, the vehicle's own checks also end in PlanError."""
    doc = copy.deepcopy(BASE)
    _mutate(doc, path, value, delete)
    f = _write(json.dumps(doc).encode())
    try:
        with contextlib.suppress(PlanError):
            vehicle.preload_plan(f)
    finally:
        f.unlink()
