"""The stack's airframe parameters (CA_*, HX_*, MPC_THR_HOVER): defaults equal the default
plant, the mixer and cascade are built from them alone, and a --vehicle file may carry them."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.control import airframe_params
from autopilot.control.airframe_params import geometry_from_store
from autopilot.control.cascade import ControlCascade
from autopilot.control.gains import control_store
from autopilot.control.mixer import MixerGeometry
from autopilot.params.registry import ParamError, default_store
from autopilot.sitl.airframe import (
    airframe_params_from_vehicle,
    configure_airframe,
    load_vehicle_file,
    true_hover_thrust,
)
from autopilot.sitl.vehicle import Vehicle
from sim.vehicle_params import DEFAULT_VEHICLE as P
from sim.vehicle_params import GRAVITY_M_S2, VehicleParamsError

CONTROL_DIR = Path(airframe_params.__file__).parent
DEFAULTS = {p.name: p.default for p in airframe_params.PARAMS}


def test_defaults_are_the_default_vehicle() -> None:
    want = airframe_params_from_vehicle(P)
    assert set(want) == set(DEFAULTS)
    for name, value in want.items():
        if name == "MPC_THR_HOVER":
            # m g / (6 kT Ωmax²) = 2.02 * 9.80665 / (6 * 8.54858e-6 * 880²)
            # = 19.80943 / 39.72012 = 0.498725; the parameter keeps four decimals
            assert value == pytest.approx(0.498725, abs=1e-6)
            assert DEFAULTS[name] == pytest.approx(value, abs=5e-5)
        else:
            assert DEFAULTS[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
    # hand-checked samples: CT = kT Ωmax² = 8.54858e-6 * 774 400 = 6.6200 N; rotor 1 (PX4
    # rotor 0) at (l √3/2, l/2) = (0.21044, 0.1215) m turning CW: KM = -kQ/kT = -0.016003
    assert DEFAULTS["CA_ROTOR0_CT"] == pytest.approx(6.6200, abs=1e-4)
    assert DEFAULTS["CA_ROTOR0_PX"] == pytest.approx(0.21044, abs=1e-5)
    assert DEFAULTS["CA_ROTOR0_PY"] == pytest.approx(0.1215, abs=1e-5)
    assert DEFAULTS["CA_ROTOR0_KM"] == pytest.approx(-0.016003, abs=1e-6)
    assert DEFAULTS["HX_BAT_V_NOM"] == 16.8  # 4 cells * 4.2 V


def test_default_geometry_is_the_thesis_hexacopter_of_the_default_vehicle() -> None:
    geom = geometry_from_store(control_store())
    ref = MixerGeometry.hexacopter(
        P.arm_length_m, P.kt_n_s2, P.kq_nm_s2, P.max_rotor_rad_s,
        P.motor_resistance_ohm, P.motor_kv_v_s, P.motor_kt_nm_a, P.battery.full_v,
    )  # fmt: skip
    assert np.allclose(geom.effectiveness(), ref.effectiveness(), rtol=1e-12, atol=0.0)
    assert geom.spin == (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)
    # 6 CT = 39.72 N: thrust-to-weight 39.72 / 19.81 = 2.0
    assert geom.thrust_max_n == pytest.approx(6 * 6.6200, abs=1e-3)
    assert geom.kq_nm_s2 == pytest.approx(P.kq_nm_s2, rel=1e-12)


def test_the_controller_package_does_not_import_sim() -> None:
    for path in sorted(CONTROL_DIR.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            assert not any(n == "sim" or n.startswith("sim.") for n in names), (path, names)


def test_changing_a_rotor_parameter_rebuilds_the_mixer() -> None:
    ps = control_store()
    c = ControlCascade(ps)
    before = c.geometry.thrust_max_n
    ps.set("CA_ROTOR0_CT", 5.0)
    # one rotor of 6.62 N replaced by one of 5.0 N: 39.72 - 1.62 = 38.10 N
    assert c.geometry.thrust_max_n == pytest.approx(before - (6.6200 - 5.0), abs=1e-3)
    assert c.mixer.geometry is c.geometry
    b = c.geometry.effectiveness()
    assert b[0, 0] == pytest.approx(5.0 / 880.0**2)


def test_drag_feedforward_follows_the_hover_thrust() -> None:
    c = ControlCascade(control_store())
    # aT g / (T_h Σ CT) = 1.0 * 9.80665 / (0.4987 * 39.7201) = 0.49507 /s ~ aT / m = 1 / 2.02
    assert c.position.drag_per_mass_1_s == pytest.approx(0.49507, abs=1e-4)
    c.set_hover_thrust(0.6)  # a heavier vehicle: m = 0.6 * 39.72 / g = 2.430 kg
    assert c.position.drag_per_mass_1_s == pytest.approx(1.0 * GRAVITY_M_S2 / (0.6 * 39.7201))


def test_true_hover_thrust_of_a_heavier_plant() -> None:
    from dataclasses import replace

    heavy = replace(P, mass_kg=P.mass_kg * 1.2)
    # 1.2 m g / (6 kT Ωmax²) = 1.2 * 19.80943 / 39.72012 = 1.2 * 0.498725 = 0.598470
    assert true_hover_thrust(heavy) == pytest.approx(0.598470, abs=1e-6)


def test_configure_airframe_sets_what_a_plant_needs() -> None:
    from dataclasses import replace

    big = replace(P, arm_length_m=0.5, kt_n_s2=1e-5)
    ps = configure_airframe(default_store(), big)
    assert ps.get("CA_ROTOR1_PY") == pytest.approx(0.5)  # rotor 2 at (0, +l)
    assert ps.get("CA_ROTOR3_CT") == pytest.approx(1e-5 * 880.0**2)  # 7.744 N


def test_vehicle_file_with_a_params_table(tmp_path: Path) -> None:
    f = tmp_path / "heavy.toml"
    f.write_text("mass_kg = 2.424\n[battery]\ncells = 4\n[params]\nMPC_THR_HOVER = 0.6\n")
    vp, pairs = load_vehicle_file(f)
    assert vp.mass_kg == 2.424 and vp.kt_n_s2 == P.kt_n_s2
    assert pairs == [("MPC_THR_HOVER", 0.6)]
    ps = default_store()
    ps.set_many(pairs, str(f))
    assert ps.get("MPC_THR_HOVER") == 0.6


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("mass_kg = 2.4\nparams = 3\n", "params"),
        ('[params]\nMPC_THR_HOVER = "high"\n', "params.MPC_THR_HOVER"),
        ("bogus = 1\n", "bogus"),
    ],
)
def test_bad_vehicle_files_name_the_field(tmp_path: Path, text: str, field: str) -> None:
    f = tmp_path / "v.toml"
    f.write_text(text)
    with pytest.raises(VehicleParamsError, match=field):
        load_vehicle_file(f)


def test_a_bad_params_table_changes_nothing() -> None:
    ps = default_store()
    with pytest.raises(ParamError, match="NO_SUCH_PARAM"):
        ps.set_many([("MPC_THR_HOVER", 0.6), ("NO_SUCH_PARAM", 1.0)], "v.toml [params]")
    with pytest.raises(ParamError, match="MPC_THR_HOVER"):
        ps.set_many([("MPC_THR_HOVER", 0.95)], "v.toml [params]")  # above its 0.8 maximum
    assert ps.get("MPC_THR_HOVER") == DEFAULTS["MPC_THR_HOVER"]
    assert math.isclose(ps.get("CA_ROTOR0_CT"), DEFAULTS["CA_ROTOR0_CT"])


def _cli_vehicle(tmp_path: Path, vehicle_text: str, params_text: str | None = None) -> Vehicle:
    from autopilot.sitl.cli import _build_vehicle, build_parser

    f = tmp_path / "plant.toml"
    f.write_text(vehicle_text)
    argv = ["run", "--vehicle", str(f)]
    if params_text is not None:
        pf = tmp_path / "user.params"
        pf.write_text(params_text)
        argv += ["--params", str(pf)]
    return _build_vehicle(build_parser(argv).parse_args(argv))  # type: ignore[no-any-return]


def test_cli_vehicle_sets_the_plant_and_its_params_table_the_stack(tmp_path: Path) -> None:
    v = _cli_vehicle(tmp_path, "mass_kg = 2.424\n[params]\nMPC_THR_HOVER = 0.6\n")
    assert v.config.vehicle.mass_kg == 2.424  # the plant
    assert v.params.get("MPC_THR_HOVER") == 0.6  # the stack, configured for it
    assert v.cascade.hover_thrust == 0.6
    # no [params]: the stack keeps its defaults (a mis-configured vehicle)
    v = _cli_vehicle(tmp_path, "mass_kg = 2.424\n")
    assert v.params.get("MPC_THR_HOVER") == DEFAULTS["MPC_THR_HOVER"]
    # --params comes after the vehicle file's table: the user's word is last
    v = _cli_vehicle(tmp_path, "[params]\nMPC_THR_HOVER = 0.6\n", "MPC_THR_HOVER 0.55\n")
    assert v.params.get("MPC_THR_HOVER") == 0.55


def test_cli_vehicle_with_a_bad_params_table_stops_naming_it(tmp_path: Path) -> None:
    from autopilot.sitl.cli import ConfigError

    with pytest.raises(ConfigError, match=r"--vehicle: .*\[params\].*NOT_A_PARAM"):
        _cli_vehicle(tmp_path, "[params]\nNOT_A_PARAM = 1\n")
