"""Fire spread (sim/fire.py) and the [fire] scenario table (sim/fire_scenario.py).

Spread rates from Rothermel (1972) and Anderson's fuel models, the elliptical shape
(Anderson 1983), arrival times by minimum travel time, states over time, the fire.npz
file, and validation errors that name the field."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.fire import (
    BURNED,
    BURNING,
    CALIBRATION,
    FLAME_MIN_K,
    NON_FUEL_STATE,
    UNBURNED,
    FireModel,
    length_to_breadth,
    load_fire_npz,
    nominal_rates,
    save_fire_npz,
    stencil,
)
from sim.world import Scenario, ScenarioError, load_scenario, scenario_from_mapping

HOME = {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0}
FIRE_SURVEY = Path(__file__).parents[2] / "sim" / "scenarios" / "fire_survey.toml"


def box(n0: float, n1: float, e0: float, e1: float) -> list[list[float]]:
    return [[n0, e0], [n0, e1], [n1, e1], [n1, e0]]


def scenario(
    *,
    wind_m_s: float = 0.0,
    from_deg: float = 0.0,
    half_m: float = 200.0,
    ignition: tuple[float, float] = (2.5, 2.5),
    fuel: str = "grass",
    moisture: float = 0.06,
    fuels: list[dict[str, Any]] | None = None,
    variation: float = 0.0,
    seed: int = 1,
    terrain: dict[str, Any] | None = None,
) -> Scenario:
    """A square fire grid of 5 m cells centred on home (cell edges on multiples of 5 m)."""
    data: dict[str, Any] = {
        "home": dict(HOME),
        "seed": seed,
        "wind": {"speed_m_s": wind_m_s, "from_deg": from_deg},
        "fire": {
            "cell_m": 5.0,
            "extent_ne_m": [[-half_m, -half_m], [half_m, half_m]],
            "default_fuel": fuel,
            "dead_fuel_moisture": moisture,
            "fuel_variation": variation,
            "residence_time_s": 120.0,
            "fuels": fuels or [],
            "ignitions": [{"ne_m": list(ignition), "time_s": 0.0}],
        },
    }
    if terrain is not None:
        data["terrain"] = terrain
    return scenario_from_mapping(data)


def model_of(sc: Scenario) -> FireModel:
    assert sc.fire is not None
    return FireModel(sc.fire, sc)


# --- spread rates --------------------------------------------------------------------------


def test_single_class_rothermel_reproduces_andersons_grass_rates() -> None:
    # Anderson (1982) tabulates 78 ch/h for model 1 and 104 ch/h for model 3 (8 % moisture,
    # 5 mi/h midflame, flat); both are single-size-class fuel beds, so Rothermel's equations
    # alone must come within a few per cent (the calibration factor is tabulated / computed).
    assert CALIBRATION["grass"] == pytest.approx(1.0, abs=0.05)
    assert CALIBRATION["tall_grass"] == pytest.approx(1.0, abs=0.05)


def test_anderson_length_to_breadth() -> None:
    # U = 0: 0.936 + 0.461 - 0.397 = 1 (a circle)
    assert float(length_to_breadth(0.0)) == pytest.approx(1.0, abs=1e-12)
    # U = 5 mi/h: 0.936 e^1.283 + 0.461 e^-0.774 - 0.397 = 3.3762 + 0.2126 - 0.397 = 3.192
    assert float(length_to_breadth(5.0)) == pytest.approx(3.192, abs=1e-3)


def test_head_with_the_wind_outruns_the_back_by_the_ellipse_ratio() -> None:
    # Wind 2 m/s from the south over grass (model 1, wind adjustment 0.36): midflame
    # 0.72 m/s = 1.6106 mi/h; L/B = 0.936 e^0.41328 + 0.461 e^-0.24932 - 0.397
    # = 1.41505 + 0.35930 - 0.397 = 1.37735; e = sqrt(L/B^2 - 1) / L/B = 0.68753;
    # head / back = (1 + e) / (1 - e) = 5.4004; head / flank = 1 / (1 - e) = 3.2003.
    m = model_of(scenario(wind_m_s=2.0, from_deg=180.0))
    rates = m.rates_at(2.5, 2.5)
    assert rates is not None
    assert rates.length_to_breadth == pytest.approx(1.37735, rel=1e-4)
    # the straight path along a grid axis is exact: 50 m north, south and east
    t_head = m.arrival_time_s(52.5, 2.5)
    t_back = m.arrival_time_s(-47.5, 2.5)
    t_flank = m.arrival_time_s(2.5, 52.5)
    assert t_head == pytest.approx(50.0 / m.head_rate_m_s, rel=1e-9)
    assert t_back / t_head == pytest.approx(5.4004, rel=1e-3)
    assert t_flank / t_head == pytest.approx(3.2003, rel=1e-3)
    assert m.rates_at(2.5, 2.5) == m.rates_at(100.0, 100.0)  # homogeneous


def test_no_wind_fire_is_a_circle_of_radius_r0_t() -> None:
    m = model_of(scenario())
    r0 = m.head_rate_m_s
    assert nominal_rates("grass", 0.06, 0.0).back_m_s == pytest.approx(r0)
    t = 100.0 / r0  # radius 100 m
    n, e = np.meshgrid(m.north_m - 2.5, m.east_m - 2.5, indexing="ij")
    dist = np.hypot(n, e)
    reached = m.arrival_s <= t
    cell = m.cell_m
    assert reached[dist <= 100.0 - cell].all()
    assert not reached[dist > 100.0 + cell].any()
    for line in m.front_polyline(t):
        r = np.hypot(line[:, 0] - 2.5, line[:, 1] - 2.5)
        assert np.all(np.abs(r - 100.0) < cell)
    # pi 100^2 = 31416 m^2, within a ring one cell wide (2 pi 100 * 5 = 3142 m^2)
    assert m.burned_area_m2(t) == pytest.approx(math.pi * 1e4, abs=3142.0)
    assert m.perimeter(t).area == pytest.approx(math.pi * 1e4, abs=3142.0)


def test_wind_driven_fire_is_the_focal_ellipse() -> None:
    # 4 m/s from 250 deg over grass: an ellipse with the ignition at its rear focus,
    # semi-major a = (head + back) t / 2, semi-minor b = a / (L/B); area pi a b.
    m = model_of(scenario(wind_m_s=4.0, from_deg=250.0, half_m=300.0, ignition=(-97.5, -97.5)))
    r = m.rates_at(-97.5, -97.5)
    assert r is not None
    assert r.head_bearing_rad == pytest.approx(math.radians(70.0))
    t = 250.0 / r.head_m_s
    a = 0.5 * (r.head_m_s + r.back_m_s) * t
    b = a / r.length_to_breadth
    assert m.burned_area_m2(t) == pytest.approx(math.pi * a * b, rel=0.05)
    n, e = np.meshgrid(m.north_m + 97.5, m.east_m + 97.5, indexing="ij")
    along = n * math.cos(r.head_bearing_rad) + e * math.sin(r.head_bearing_rad)
    assert along[m.arrival_s <= t].max() == pytest.approx(250.0, abs=m.cell_m)


def test_upslope_head_rate_has_rothermels_slope_factor() -> None:
    # A plane rising 0.2 m per metre north, no wind. Grass: load 0.74 t/ac = 0.033976
    # lb/ft^2, depth 1 ft, beta = 0.033976 / 32 = 0.00106175; phi_s = 5.275 beta^-0.3
    # tan^2 = 5.275 * 7.8022 * 0.04 = 1.6463: upslope head rate = R0 (1 + 1.6463).
    terrain = {
        "kind": "grid",
        "origin_ne_m": [-400.0, -400.0],
        "spacing_m": 50.0,
        "heights_m": [[0.2 * (-400.0 + 50.0 * i)] * 17 for i in range(17)],  # south to north
    }
    m = model_of(scenario(terrain=terrain))
    r0 = nominal_rates("grass", 0.06, 0.0).head_m_s
    rates = m.rates_at(2.5, 2.5)
    assert rates is not None
    assert rates.head_m_s == pytest.approx(r0 * 2.6463, rel=1e-4)
    assert rates.head_bearing_rad == pytest.approx(0.0, abs=1e-9)  # up the slope = north
    assert m.arrival_time_s(52.5, 2.5) < m.arrival_time_s(-47.5, 2.5)


# --- barriers ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "road",
    [
        box(-200.0, 200.0, 20.0, 25.0),  # one cell column wide, along the grid
        [[-200.0, 80.0], [-200.0, 88.0], [200.0, 48.0], [200.0, 40.0]],  # oblique, 8 m
    ],
)
def test_no_spread_through_a_non_fuel_strip(road: list[list[float]]) -> None:
    road_area = {"name": "road", "model": "none", "polygon_ne_m": road}
    m = model_of(scenario(wind_m_s=6.0, from_deg=270.0, fuels=[road_area]))
    n, e = np.meshgrid(m.north_m, m.east_m, indexing="ij")
    # which side of the road's centre line a cell is on (the road runs from n = -200 to 200)
    mid_south = 0.5 * (road[0][1] + road[1][1])
    mid_north = 0.5 * (road[2][1] + road[3][1])
    centre_e = mid_south + (n + 200.0) / 400.0 * (mid_north - mid_south)
    east = e > centre_e
    assert np.isfinite(m.arrival_s[~east & m.burnable]).all()  # the west side all burns
    assert np.isinf(m.arrival_s[east]).all()
    assert np.count_nonzero(m.state_at(1e6) == NON_FUEL_STATE) > 0


@settings(max_examples=15, deadline=None)
@given(
    wind=st.floats(0.0, 10.0),
    from_deg=st.floats(0.0, 359.9),
    variation=st.floats(0.0, 0.3),
    seed=st.integers(0, 1000),
)
def test_fire_never_outruns_its_fastest_head_nor_jumps_a_road(
    wind: float, from_deg: float, variation: float, seed: int
) -> None:
    # A cell reached through straight steps of at most the head rate cannot be reached
    # sooner than distance / fastest head rate; a 5 m road at e = 30..35 stops everything.
    road = {"name": "road", "model": "none", "polygon_ne_m": box(-100.0, 100.0, 30.0, 35.0)}
    sc = scenario(
        wind_m_s=wind, from_deg=from_deg, half_m=100.0, fuels=[road], variation=variation, seed=seed
    )
    m = model_of(sc)
    n, e = np.meshgrid(m.north_m - 2.5, m.east_m - 2.5, indexing="ij")
    reached = np.isfinite(m.arrival_s)
    fastest = float(m.head_rate_grid_m_s.max())
    assert np.all(m.arrival_s[reached] >= np.hypot(n, e)[reached] / fastest * (1 - 1e-9))
    assert not reached[:, m.east_m > 35.0].any()
    areas = [m.burned_area_m2(t) for t in (0.0, 100.0, 1000.0, 1e4)]
    assert areas == sorted(areas)


def test_stencil_walks_each_segment_through_the_cells_it_crosses() -> None:
    steps = {(s.dr, s.dc): s for s in stencil(2)}
    assert len(steps) == 16  # 8 king + 8 knight moves
    knight = steps[(1, 2)]
    # centre (0,0) to (1,2): through (0,1) and (1,1), 1/4 + 1/4 + 1/4 + 1/4 of the length
    assert [c[:2] for c in knight.cells] == [(0, 0), (0, 1), (1, 1), (1, 2)]
    assert [c[2] for c in knight.cells] == pytest.approx([0.25, 0.25, 0.25, 0.25])
    diag = steps[(1, 1)]
    assert [c[:2] for c in diag.cells] == [(0, 0), (1, 1)]
    assert diag.corners == ((1, 0, 0, 1),)  # the two cells beside the shared vertex
    assert len(stencil(5)) == 80  # gcd(dr, dc) = 1 in the 11 x 11 square


def test_diagonal_step_cannot_slip_between_two_touching_barrier_cells() -> None:
    # a one-cell staircase of non-fuel cells along n = e (8-connected)
    cells = [
        {
            "name": f"c{k}",
            "model": "none",
            "polygon_ne_m": box(5.0 * k, 5.0 * k + 5, 5.0 * k, 5.0 * k + 5),
        }
        for k in range(-40, 40)
    ]
    m = model_of(scenario(wind_m_s=5.0, from_deg=315.0, ignition=(52.5, 2.5), fuels=cells))
    n, e = np.meshgrid(m.north_m, m.east_m, indexing="ij")
    assert np.isinf(m.arrival_s[e > n + 5.0]).all()  # south-east of the staircase
    assert np.isfinite(m.arrival_s[(n > e + 5.0)]).all()


# --- states over time ----------------------------------------------------------------------


def test_a_cell_burns_for_the_residence_time_then_is_burned_out() -> None:
    m = model_of(scenario(wind_m_s=3.0, from_deg=200.0))
    n_m, e_m = 42.5, 22.5
    i, j = m.cell_of(n_m, e_m) or (0, 0)
    t_a = m.arrival_time_s(n_m, e_m)
    assert math.isfinite(t_a) and t_a > 0.0
    before, during, end = t_a - 1e-6, t_a + 60.0, t_a + 120.0
    assert m.state_at(before)[i, j] == UNBURNED
    assert m.state_at(t_a)[i, j] == BURNING
    assert m.state_at(t_a + 119.999)[i, j] == BURNING
    assert m.state_at(end)[i, j] == BURNED
    assert not m.is_burning(n_m, e_m, before)
    assert m.is_burning(n_m, e_m, during)
    assert not m.is_burning(n_m, e_m, end)
    assert m.intensity_kw_m(n_m, e_m, before) == 0.0
    assert m.intensity_kw_m(n_m, e_m, end) == 0.0
    assert m.intensity_kw_m(n_m, e_m, t_a) == m.intensity_grid_kw_m[i, j] > 0.0
    assert m.temperature_k(n_m, e_m, t_a) >= FLAME_MIN_K
    assert m.temperature_k(n_m, e_m, before) == 300.0
    assert m.temperature_k(n_m, e_m, end) == 300.0
    assert m.temperature_k(n_m, e_m, t_a) > m.temperature_k(n_m, e_m, during) > 300.0
    grid = m.temperature_grid_k(during)
    assert grid[i, j] == pytest.approx(m.temperature_k(n_m, e_m, during))
    assert not m.is_burning(1e4, 1e4, during)  # outside the grid: nothing


def test_byram_intensity_of_the_head() -> None:
    # I = H w R: 18000 kJ/kg * 0.74 t/ac (0.16588 kg/m^2) * R_head, on the head's axis
    m = model_of(scenario(wind_m_s=3.0, from_deg=180.0))
    i, j = m.cell_of(102.5, 2.5) or (0, 0)
    expected = 18000.0 * 0.74 * 0.224170 * m.head_rate_m_s
    assert m.intensity_grid_kw_m[i, j] == pytest.approx(expected, rel=1e-3)


def test_same_seed_same_fire_other_seed_other_fire() -> None:
    a = model_of(scenario(wind_m_s=4.0, from_deg=240.0, variation=0.2, seed=7))
    b = model_of(scenario(wind_m_s=4.0, from_deg=240.0, variation=0.2, seed=7))
    c = model_of(scenario(wind_m_s=4.0, from_deg=240.0, variation=0.2, seed=8))
    np.testing.assert_array_equal(a.arrival_s, b.arrival_s)
    np.testing.assert_array_equal(a.intensity_grid_kw_m, b.intensity_grid_kw_m)
    assert not np.array_equal(a.arrival_s, c.arrival_s)
    rng = np.random.default_rng(7)
    sc = scenario(variation=0.2)
    assert sc.fire is not None
    d = FireModel(sc.fire, sc, rng=rng)
    assert not np.array_equal(d.arrival_s, model_of(sc).arrival_s)


def test_fire_npz_round_trip(tmp_path: Path) -> None:
    m = model_of(scenario(wind_m_s=4.0, from_deg=240.0, half_m=100.0))
    times = [0.0, 300.0, 600.0]
    path = save_fire_npz(tmp_path / "fire.npz", m, times)
    with np.load(path) as z:
        assert set(z.files) == {"times_s", "state", "origin_ne_m", "cell_m", "arrival_s"}
        assert z["state"].dtype == np.int8
        assert z["state"].shape == (3, 40, 40)
    f = load_fire_npz(path)
    np.testing.assert_array_equal(f.times_s, times)
    np.testing.assert_array_equal(f.state[1], m.state_at(300.0))
    np.testing.assert_array_equal(f.arrival_s, m.arrival_s)
    assert f.origin_ne_m.tolist() == [-100.0, -100.0]
    assert f.cell_m == 5.0
    assert set(np.unique(f.state[2]).tolist()) <= {NON_FUEL_STATE, UNBURNED, BURNING, BURNED}


# --- scenarios -----------------------------------------------------------------------------


def test_default_fire_scenario() -> None:
    sc = load_scenario(FIRE_SURVEY)
    m = model_of(sc)
    assert m.head_rate_m_s == pytest.approx(0.5, abs=0.01)
    assert m.state_at(0.0)[m.cell_of(0.0, 0.0) or (0, 0)] == NON_FUEL_STATE  # take-off pad
    # the head advances 300 s * 0.5 m/s = 150 m toward 060 deg in five minutes (10 %)
    n, e = np.meshgrid(m.north_m - 200.0, m.east_m + 300.0, indexing="ij")
    along = n * math.cos(math.radians(60.0)) + e * math.sin(math.radians(60.0))
    d300 = along[m.arrival_s <= 300.0].max()
    d600 = along[m.arrival_s <= 600.0].max()
    assert (d600 - d300) / 300.0 == pytest.approx(0.5, rel=0.1)
    assert np.isinf(m.arrival_s[:, m.east_m > 160.0]).all()  # the farm road holds it


def test_scenarios_without_fire_have_none() -> None:
    assert load_scenario(FIRE_SURVEY.with_name("urban.toml")).fire is None
    assert load_scenario(FIRE_SURVEY.with_name("open_field.toml")).fire is None


def _fire_data() -> dict[str, Any]:
    return {
        "home": dict(HOME),
        "fire": {
            "extent_ne_m": [[-100.0, -100.0], [100.0, 100.0]],
            "fuels": [{"model": "grass", "polygon_ne_m": box(0.0, 10.0, 0.0, 10.0)}],
            "ignitions": [{"ne_m": [5.0, 5.0], "time_s": 0.0}],
        },
    }


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("cell_m",), -5.0, "fire.cell_m: must be > 0"),
        (("cell_m",), 500.0, "fire.cell_m: larger than the extent"),
        (("cell_m",), 0.1, "fire.cell_m: 2000 x 2000 cells"),
        (("extent_ne_m",), [[0.0, 0.0]], "fire.extent_ne_m: expected"),
        (("extent_ne_m",), [[0.0, 0.0], [0.0, 10.0]], "fire.extent_ne_m: the north-east"),
        (("extent_ne_m",), [[0.0, 0.0], [10.0, "x"]], "fire.extent_ne_m[1][1]: expected a number"),
        (("default_fuel",), "lava", "fire.default_fuel: must be one of"),
        (("dead_fuel_moisture",), 1.5, "fire.dead_fuel_moisture: a fraction"),
        (("fuel_variation",), 0.9, "fire.fuel_variation: must be <= 0.5"),
        (("residence_time_s",), 0.0, "fire.residence_time_s: must be > 0"),
        (("colour",), "red", "fire.colour: unknown field"),
        (("fuels", 0, "model"), "peat", "fire.fuels[0].model: must be one of"),
        (("fuels", 0, "polygon_ne_m"), [[0.0, 0.0]], "fire.fuels[0].polygon_ne_m: needs at least"),
        (("ignitions", 0, "ne_m"), [500.0, 0.0], "fire.ignitions[0].ne_m: [500.0, 0.0] is outside"),
        (("ignitions", 0, "time_s"), -1.0, "fire.ignitions[0].time_s: must be >= 0"),
        (("ignitions", 0, "ne_m"), None, "fire.ignitions[0].ne_m: missing"),
    ],
)
def test_fire_table_errors_name_the_field(
    path: tuple[str | int, ...], value: object, message: str
) -> None:
    data = copy.deepcopy(_fire_data())
    node: Any = data["fire"]
    for key in path[:-1]:
        node = node[key]
    if value is None:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    with pytest.raises(ScenarioError) as e:
        scenario_from_mapping(data)
    assert str(e.value).startswith(message)


def test_fuel_model_is_required_and_ignition_must_be_on_fuel() -> None:
    data = _fire_data()
    del data["fire"]["fuels"][0]["model"]
    with pytest.raises(ScenarioError, match=r"^fire\.fuels\[0\]\.model: missing"):
        scenario_from_mapping(data)
    data = _fire_data()
    data["fire"]["ignitions"][0]["ne_m"] = [50.0, 50.0]  # default fuel "none" there
    sc = scenario_from_mapping(data)
    assert sc.fire is not None
    with pytest.raises(ScenarioError, match=r"^fire\.ignitions\[0\]\.ne_m: .* cannot burn"):
        FireModel(sc.fire, sc)
