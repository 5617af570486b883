"""The registry is the one source of parameters: names, ranges and the generated docs agree."""

from __future__ import annotations

from pathlib import Path

import pytest

from autopilot.params.registry import (
    MAX_NAME_LEN,
    ParamDef,
    ParamError,
    ParamStore,
    all_param_defs,
    default_store,
    markdown_reference,
)

DOCS = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


def test_docs_parameters_md_is_generated_from_the_registry() -> None:
    # regenerate with: hexsitl params --write docs/parameters.md
    assert DOCS.read_text() == markdown_reference(all_param_defs())


def test_every_parameter_is_unique_named_and_documented() -> None:
    defs = all_param_defs()
    names = [d.name for d in defs]
    assert len(names) == len(set(names))
    for d in defs:
        assert 1 <= len(d.name) <= MAX_NAME_LEN
        assert d.doc.strip(), d.name
        assert d.min <= d.default <= d.max, d.name


def test_the_px4_names_scripts_rely_on_are_present() -> None:
    store = default_store()
    for name in (
        "MIS_TAKEOFF_ALT",
        "RTL_RETURN_ALT",
        "SYS_FAILURE_EN",
        "NAV_ACC_RAD",
        "MPC_XY_P",
        "MC_ROLLRATE_P",
        "MPC_TILTMAX_AIR",
    ):
        assert name in store


def test_set_refuses_out_of_range_and_keeps_the_old_value() -> None:
    store = ParamStore([ParamDef("TEST_P", 1.0, 0.0, 2.0, "m", "a test")])
    with pytest.raises(ParamError, match="TEST_P"):
        store.set("TEST_P", 3.0)
    assert store.get("TEST_P") == 1.0
    assert store.set("TEST_P", 1.5) == 1.5


def test_integer_params_round_and_index_is_stable() -> None:
    store = ParamStore(
        [ParamDef("B_INT", 1, 0, 10, "", "int", True), ParamDef("A_F", 0.5, 0, 1, "", "f")]
    )
    assert store.set("B_INT", 2.6) == 3.0
    # param_index is the sorted order, so PARAM_REQUEST_READ by index is stable
    assert store.name_at(0) == "A_F" and store.index_of("B_INT") == 1


def test_bad_parameter_file_changes_nothing(tmp_path: Path) -> None:
    store = default_store()
    before = store.get("MIS_TAKEOFF_ALT")
    f = tmp_path / "p.toml"
    f.write_text("MIS_TAKEOFF_ALT = 7.0\nMPC_TILTMAX_AIR = 1000.0\n")
    with pytest.raises(ParamError, match="MPC_TILTMAX_AIR"):
        store.load_file(f)
    assert store.get("MIS_TAKEOFF_ALT") == before
