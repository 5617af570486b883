"""Surface-fire behaviour of one fuel: Rothermel (1972) spread rate, the Anderson (1983)
spread ellipse and Byram (1959) flame length, in closed form.

Anderson's (1982) fire behaviour fuel models are reduced to their fine dead fuel and
calibrated to his tabulated rate; everything here is per fuel bed, with no grid: the grid,
the arrival times and the queries are sim/fire.py's :class:`~sim.fire.FireModel`.
docs/fire_model.md has the equations and sources.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

NON_FUEL = "none"
"""The fuel name of ground that never burns (buildings, roads, water, the take-off pad)."""

# unit conversions (Rothermel's model is published in English units)
FT_M = 0.3048
MPH_M_S = 0.44704
FT_MIN_M_S = FT_M / 60.0
CHAIN_H_M_S = 66.0 * FT_M / 3600.0
"""1 chain per hour (66 ft / h), the unit of Anderson's (1982) rate table."""
T_AC_LB_FT2 = 2000.0 / 43560.0
"""1 short ton per acre in lb / ft^2."""
T_AC_KG_M2 = 2000.0 * 0.45359237 / 4046.8564224

HEAT_CONTENT_BTU_LB = 8000.0
"""Rothermel's h for all of Anderson's models."""
BYRAM_HEAT_KJ_KG = 18000.0
"""Low heat of combustion H in Byram's I = H w R (Alexander 1982)."""
PARTICLE_DENSITY_LB_FT3 = 32.0
TOTAL_MINERAL = 0.0555
EFFECTIVE_MINERAL = 0.010

REFERENCE_MOISTURE = 0.08
REFERENCE_MIDFLAME_MPH = 5.0
"""Conditions of Anderson's (1982) rate table: 8 % dead fuel moisture, 5 mi/h, flat."""


@dataclass(frozen=True, slots=True)
class FuelModel:
    """One of Anderson's (1982) fuel models, reduced to its fine (1-h) dead fuel.

    Parameters are in the units of the source table (the names say which); the model
    converts. ``reference_ros_ch_h`` is Anderson's rate at 8 % moisture, 5 mi/h midflame
    wind, flat ground: the single-class Rothermel rate is scaled to meet it."""

    name: str
    anderson_number: int
    load_t_ac: float
    """1-h dead fuel load."""
    sav_1_ft: float
    """Surface-area-to-volume ratio of the 1-h fuel."""
    depth_ft: float
    moisture_of_extinction: float
    wind_adjustment: float
    """Midflame / 20-ft wind (Andrews 2012; sheltered under a canopy for the timber models)."""
    reference_ros_ch_h: float

    @property
    def load_kg_m2(self) -> float:
        return self.load_t_ac * T_AC_KG_M2

    @property
    def flame_residence_s(self) -> float:
        """Anderson (1969): flaming residence time 384 / sigma minutes."""
        return 384.0 / self.sav_1_ft * 60.0


FUEL_MODELS: dict[str, FuelModel] = {
    m.name: m
    for m in (
        FuelModel("grass", 1, 0.74, 3500.0, 1.0, 0.12, 0.36, 78.0),
        FuelModel("tall_grass", 3, 3.01, 1500.0, 2.5, 0.25, 0.44, 104.0),
        FuelModel("shrub", 6, 1.50, 1750.0, 2.5, 0.25, 0.44, 32.0),
        FuelModel("timber_litter", 8, 1.50, 2000.0, 0.2, 0.30, 0.15, 1.6),
        FuelModel("hardwood_litter", 9, 2.92, 2500.0, 0.2, 0.25, 0.15, 7.5),
        FuelModel("forest", 10, 3.01, 2000.0, 1.0, 0.25, 0.15, 7.9),
    )
}
"""Names usable in a scenario's [fire] table (plus "none")."""


@dataclass(frozen=True, slots=True)
class Rothermel:
    """Single-class Rothermel (1972) terms for a fuel bed (English units, as published)."""

    no_wind_ft_min: NDArray[np.float64]
    """R0: rate with neither wind nor slope."""
    wind_coef: NDArray[np.float64]
    """C (beta / beta_op)^-E: phi_w = wind_coef U^B, U midflame in ft/min."""
    wind_exp: float
    """B."""
    slope_coef: NDArray[np.float64]
    """5.275 beta^-0.3: phi_s = slope_coef tan^2(slope)."""
    reaction_btu_ft2_min: NDArray[np.float64]


def rothermel(
    fuel: FuelModel, load_lb_ft2: NDArray[np.float64] | float, moisture: float
) -> Rothermel:
    """Rothermel's (1972) equations for one size class (vectorised over the load)."""
    w0 = np.asarray(load_lb_ft2, dtype=np.float64)
    sigma = fuel.sav_1_ft
    rho_b = w0 / fuel.depth_ft
    beta = rho_b / PARTICLE_DENSITY_LB_FT3
    beta_op = 3.348 * sigma**-0.8189
    ratio = beta / beta_op
    gamma_max = sigma**1.5 / (495.0 + 0.0594 * sigma**1.5)
    a = 133.0 * sigma**-0.7913
    gamma = gamma_max * ratio**a * np.exp(a * (1.0 - ratio))
    wn = w0 * (1.0 - TOTAL_MINERAL)
    rm = min(moisture / fuel.moisture_of_extinction, 1.0)
    eta_m = 1.0 - 2.59 * rm + 5.11 * rm**2 - 3.52 * rm**3
    eta_s = 0.174 * EFFECTIVE_MINERAL**-0.19
    i_r = gamma * wn * HEAT_CONTENT_BTU_LB * eta_m * eta_s
    xi = np.exp((0.792 + 0.681 * sigma**0.5) * (beta + 0.1)) / (192.0 + 0.2595 * sigma)
    eps = math.exp(-138.0 / sigma)
    q_ig = 250.0 + 1116.0 * moisture
    r0 = i_r * xi / (rho_b * eps * q_ig)
    c = 7.47 * math.exp(-0.133 * sigma**0.55)
    b = 0.02526 * sigma**0.54
    e = 0.715 * math.exp(-3.59e-4 * sigma)
    return Rothermel(r0, c * ratio**-e, b, 5.275 * beta**-0.3, i_r)


def _calibration(fuel: FuelModel) -> float:
    """Anderson's tabulated rate / the single-class rate at the table's conditions."""
    r = rothermel(fuel, fuel.load_t_ac * T_AC_LB_FT2, REFERENCE_MOISTURE)
    u = REFERENCE_MIDFLAME_MPH * MPH_M_S / FT_MIN_M_S
    ros_ft_min = float(r.no_wind_ft_min) * (1.0 + float(r.wind_coef) * u**r.wind_exp)
    return fuel.reference_ros_ch_h * CHAIN_H_M_S / (ros_ft_min * FT_MIN_M_S)


CALIBRATION = {name: _calibration(m) for name, m in FUEL_MODELS.items()}


def length_to_breadth(midflame_mph: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """Anderson (1983): L/B = 0.936 e^(0.2566 U) + 0.461 e^(-0.1548 U) - 0.397, U in mi/h."""
    u = np.asarray(midflame_mph, dtype=np.float64)
    return 0.936 * np.exp(0.2566 * u) + 0.461 * np.exp(-0.1548 * u) - 0.397


def eccentricity(lb: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """Of an ellipse of length-to-breadth ratio ``lb``: sqrt(lb^2 - 1) / lb."""
    x = np.maximum(np.asarray(lb, dtype=np.float64), 1.0)
    return np.sqrt(x * x - 1.0) / x


@dataclass(frozen=True, slots=True)
class SpreadRates:
    """The spread ellipse at a cell."""

    head_m_s: float
    back_m_s: float
    flank_m_s: float
    """Perpendicular to the head direction, from the ignition (focus) point."""
    head_bearing_rad: float
    """Direction of the head, clockwise from north."""
    length_to_breadth: float
    eccentricity: float


def ellipse_rates(head: float, ecc: float, bearing: float, lb: float) -> SpreadRates:
    """The ellipse of a head rate, eccentricity, head bearing and length-to-breadth ratio."""
    return SpreadRates(head, head * (1.0 - ecc) / (1.0 + ecc), head * (1.0 - ecc), bearing, lb, ecc)


def nominal_rates(fuel_name: str, moisture: float, wind_m_s: float) -> SpreadRates:
    """The spread ellipse of a fuel model at its mean load on flat ground (the head runs
    downwind; ``head_bearing_rad`` is reported as 0)."""
    m = FUEL_MODELS[fuel_name]
    r = rothermel(m, m.load_t_ac * T_AC_LB_FT2, moisture)
    u_mid_m_s = wind_m_s * m.wind_adjustment
    phi = float(r.wind_coef) * (u_mid_m_s / FT_MIN_M_S) ** r.wind_exp
    head = float(r.no_wind_ft_min) * FT_MIN_M_S * CALIBRATION[fuel_name] * (1.0 + phi)
    lb = float(length_to_breadth(u_mid_m_s / MPH_M_S))
    return ellipse_rates(head, float(eccentricity(lb)), 0.0, lb)


def byram_flame_length_m(intensity_kw_m: float) -> float:
    """Byram (1959): L = 0.0775 I^0.46 (m, I in kW/m)."""
    return 0.0775 * max(intensity_kw_m, 0.0) ** 0.46
