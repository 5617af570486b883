"""A gimballed LWIR thermal camera: footprint on the ground, and fire detections per frame.

The camera knows nothing of where the vehicle is: it sees the true world from its true
pose and reports detections in pixel coordinates. Geolocating them is the vehicle's job
(``autopilot.payload.fire_detection``) with its own estimate, so estimation error shows up in
where fires are reported. :meth:`ThermalCamera.measure` splits a frame into the
measurement the stack gets (:class:`autopilot.msg.camera.CameraFrame`: pixels, temperature,
confidence) and the truth the simulator logs (:class:`HotSpotTruth`: which hot spots are
false alarms and where each really is, detections_truth.csv, for scoring only). The model
is documented in docs/thermal_camera.md.

Frames. Camera frame: x along the optical axis, y to the image right, z to the image
bottom. Its earth orientation is yaw psi then pitch theta (MAVLink gimbal angles: theta
-90 deg = nadir), roll 0 (stabilised gimbal): R_cam->ned = Rz(psi) Ry(theta). Pixels:
continuous (u, v) with u right in [0, width), v down in [0, height); pixel i covers
[i, i + 1), the image centre is (width / 2, height / 2); pinhole, no distortion.

Default camera: FLIR Vue Pro R 640 with the 13 mm lens (FLIR datasheet: 640 x 512 px,
17 um pitch, 45 deg x 35 deg FOV, 7.5-13.5 um band, NETD < 50 mK, scene range to
+500 deg C in low gain, 30 Hz / 9 Hz export). Detection runs on a few frames per second.

Cost: one frame over a few hundred burning 5 m cells is ~0.2 ms (numpy, vectorised over
cells); the footprint (a shapely clip) ~40 us.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry.polygon import orient

from autopilot.msg.camera import CameraFrame, CameraInfo, GimbalAttitude, HotSpot

Vec3 = tuple[float, float, float]
PointNE = tuple[float, float]
FloatArray = npt.NDArray[np.float64]

PLANCK_C2_M_K = 1.438776877e-2
"""Second radiation constant h c / k_B."""


class FireField(Protocol):
    """What the camera needs from a fire model (sim/fire.py adapts to this).

    ``burning_cells_in`` returns a float array of shape (k, 4), one row per burning cell
    whose centre lies in the box [n_min, n_max] x [e_min, e_max] at time ``t_s``, columns
    (n_m, e_m, intensity_kw_m, temperature_k): the cell centre (NED metres about home, on
    the ground), Byram fireline intensity of the front in the cell, and the temperature of
    the burning material (flames / embers, ~800-1200 K). Cells not burning are not
    returned; an empty result has shape (0, 4). The camera reads ``cell_size_m`` to turn
    intensity into a flaming area.
    """

    @property
    def cell_size_m(self) -> float: ...

    def burning_cells_in(
        self, n_min_m: float, n_max_m: float, e_min_m: float, e_max_m: float, t_s: float
    ) -> FloatArray: ...


@dataclass(frozen=True, slots=True)
class ThermalCameraParams:
    """Sensor, optics and detector parameters (SI units)."""

    hfov_rad: float = math.radians(45.0)
    vfov_rad: float = math.radians(35.0)
    width_px: int = 640
    height_px: int = 512
    frame_rate_hz: float = 2.0
    """Rate of the detector, not of the video (which runs at 9-30 Hz)."""
    band_wavelength_m: float = 10.0e-6
    """Effective wavelength of the 7.5-13.5 um band for brightness temperatures."""
    background_k: float = 300.0
    """Apparent temperature of unburnt ground."""
    saturation_k: float = 773.15
    """Brightest apparent temperature the sensor reports (500 deg C, low gain)."""
    netd_k: float = 0.05
    """Noise-equivalent temperature difference (sets the noise on reported temperatures)."""
    contrast_50_k: float = 20.0
    """Hot-spot contrast over background detected half the time (the detector's threshold,
    far above NETD so sun-warmed ground and rocks are not flagged)."""
    contrast_spread_k: float = 4.0
    """Logistic width of the contrast factor."""
    size_50_px: float = 1.0
    """Apparent hot area (pixels) detected half the time (the blob filter)."""
    size_spread_log2: float = 0.5
    """Logistic width of the size factor, in octaves of area: 1/4 px -> p ~ 2 %."""
    false_alarms_per_frame: float = 0.02
    """Poisson mean of false hot spots per frame over an all-ground image."""
    max_range_m: float = 500.0
    """Slant range beyond which nothing is evaluated (and the footprint is clipped)."""
    reaction_intensity_kw_m2: float = 500.0
    """Flame-zone heat release per area: flame depth = intensity / this (Byram)."""
    max_detections_per_frame: int = 32
    """At most this many fire detections per frame (a random subset when more)."""

    def __post_init__(self) -> None:
        self.info()  # the data sheet checks the optics, resolution and rate (ValueError)

    @property
    def fx_px(self) -> float:
        """Focal length in pixels across the image (the data sheet's pinhole model)."""
        return self.info().fx_px

    @property
    def fy_px(self) -> float:
        return self.info().fy_px

    @property
    def frame_interval_us(self) -> int:
        return self.info().frame_interval_us

    def info(self) -> CameraInfo:
        """The camera's description for the flight stack (its data sheet): optics,
        resolution, detector rate and range, none of the detector's statistics."""
        return CameraInfo(
            self.hfov_rad,
            self.vfov_rad,
            self.width_px,
            self.height_px,
            self.frame_rate_hz,
            self.max_range_m,
        )


@dataclass(frozen=True, slots=True)
class CameraPose:
    """Position of the camera (NED about home) and earth orientation of its optical axis."""

    pos_ned_m: Vec3
    yaw_rad: float
    pitch_rad: float


@dataclass(frozen=True, slots=True)
class Footprint:
    """The ground the image sees (flat ground at one height), clipped at max range."""

    polygon_ne_m: tuple[PointNE, ...]
    """Exterior ring, counter-clockwise in (n, e), not closed; empty if no ground is seen."""
    area_m2: float
    centre_ne_m: PointNE | None
    """Where the optical axis meets the ground (None above the horizon / out of range)."""
    gsd_across_m: float
    """Ground size of the centre pixel across the image (inf if no centre)."""
    gsd_along_m: float
    """Ground size of the centre pixel along the image's vertical (inf if no centre)."""

    @property
    def bounds_ne_m(self) -> tuple[float, float, float, float]:
        """(n_min, n_max, e_min, e_max) of the polygon (all nan when empty)."""
        if not self.polygon_ne_m:
            return (math.nan, math.nan, math.nan, math.nan)
        ns = [p[0] for p in self.polygon_ne_m]
        es = [p[1] for p in self.polygon_ne_m]
        return (min(ns), max(ns), min(es), max(es))


@dataclass(frozen=True, slots=True)
class Detection:
    """One hot spot the camera flags in one frame (pixels plus truth for bookkeeping)."""

    u_px: float
    v_px: float
    temperature_k: float
    """Apparent (brightness) temperature of the hottest pixel."""
    confidence: float
    """Detector score in [0, 1]: the model's detection probability for this hot spot."""
    false_alarm: bool
    """Truth: not a fire (the vehicle must not read this)."""
    true_n_m: float
    """Truth: the ground point the hot spot really is at."""
    true_e_m: float


@dataclass(frozen=True, slots=True)
class ThermalFrame:
    time_s: float
    detections: tuple[Detection, ...]
    footprint: Footprint


# --- geometry ------------------------------------------------------------------------------


def camera_rotation(yaw_rad: float, pitch_rad: float) -> tuple[Vec3, Vec3, Vec3]:
    """Columns of R_cam->ned = Rz(yaw) Ry(pitch): the NED directions of camera x, y, z."""
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    return (cy * cp, sy * cp, -sp), (-sy, cy, 0.0), (cy * sp, sy * sp, cp)


def pixel_to_ray_ned(
    u_px: float, v_px: float, params: ThermalCameraParams, yaw_rad: float, pitch_rad: float
) -> Vec3:
    """NED direction (not unit) of the ray through pixel (u, v): R (1, y/x, z/x)."""
    a = (u_px - 0.5 * params.width_px) / params.fx_px
    b = (v_px - 0.5 * params.height_px) / params.fy_px
    cx, cy, cz = camera_rotation(yaw_rad, pitch_rad)
    return (
        cx[0] + a * cy[0] + b * cz[0],
        cx[1] + a * cy[1] + b * cz[1],
        cx[2] + a * cy[2] + b * cz[2],
    )


def ray_to_ground(pos_ned_m: Vec3, ray_ned: Vec3, ground_up_m: float) -> PointNE | None:
    """(n, e) where the ray from ``pos_ned_m`` meets the plane ``up = ground_up_m``.

    None if the ray does not descend or the camera is not above that plane.
    """
    height_m = -pos_ned_m[2] - ground_up_m
    if height_m <= 0.0 or ray_ned[2] <= 0.0:
        return None
    t = height_m / ray_ned[2]
    return pos_ned_m[0] + t * ray_ned[0], pos_ned_m[1] + t * ray_ned[1]


def pixel_to_ground(
    u_px: float, v_px: float, params: ThermalCameraParams, pose: CameraPose, ground_up_m: float
) -> PointNE | None:
    """Ground point seen at pixel (u, v) from ``pose`` (flat ground), or None."""
    ray = pixel_to_ray_ned(u_px, v_px, params, pose.yaw_rad, pose.pitch_rad)
    return ray_to_ground(pose.pos_ned_m, ray, ground_up_m)


def ground_to_pixel(
    n_m: float, e_m: float, ground_up_m: float, params: ThermalCameraParams, pose: CameraPose
) -> tuple[float, float] | None:
    """Pixel (u, v) where the ground point appears, or None if behind the camera.

    The result may lie outside the image; callers check the bounds.
    """
    cx, cy, cz = camera_rotation(pose.yaw_rad, pose.pitch_rad)
    p = pose.pos_ned_m
    dn, de, dd = n_m - p[0], e_m - p[1], -ground_up_m - p[2]
    xc = cx[0] * dn + cx[1] * de + cx[2] * dd
    if xc <= 0.0:
        return None
    yc = cy[0] * dn + cy[1] * de + cy[2] * dd
    zc = cz[0] * dn + cz[1] * de + cz[2] * dd
    return (
        0.5 * params.width_px + params.fx_px * yc / xc,
        0.5 * params.height_px + params.fy_px * zc / xc,
    )


def nadir_footprint_size_m(height_m: float, params: ThermalCameraParams) -> tuple[float, float]:
    """(across, along) ground size of a nadir image: 2 h tan(hfov/2), 2 h tan(vfov/2)."""
    return (
        2.0 * height_m * math.tan(0.5 * params.hfov_rad),
        2.0 * height_m * math.tan(0.5 * params.vfov_rad),
    )


def ground_sample_distance_m(
    pose: CameraPose, ground_up_m: float, params: ThermalCameraParams
) -> tuple[float, float]:
    """(across, along) ground size of the centre pixel; (inf, inf) if the axis misses.

    Slant range r = h / sin(depression); across = r / fx; along = r / (fy sin(depression))
    (the vertical pixel is stretched on the ground by the oblique view).
    """
    height_m = -pose.pos_ned_m[2] - ground_up_m
    sin_dep = -math.sin(pose.pitch_rad)
    if height_m <= 0.0 or sin_dep <= 1e-9:
        return math.inf, math.inf
    r = height_m / sin_dep
    if r > params.max_range_m:
        return math.inf, math.inf
    return r / params.fx_px, r / (params.fy_px * sin_dep)


def _clip_down(rays: list[Vec3], min_down: float) -> list[Vec3]:
    """Sutherland-Hodgman: the part of the image-plane polygon whose rays point down.

    Directions on the image plane are linear in the corner directions, so clipping the
    polygon of corner vectors by the half-space ``d >= min_down`` is exact.
    """
    out: list[Vec3] = []
    m = len(rays)
    for i in range(m):
        a, b = rays[i - 1], rays[i]
        a_in, b_in = a[2] >= min_down, b[2] >= min_down
        if a_in != b_in:
            t = (min_down - a[2]) / (b[2] - a[2])
            out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), min_down))
        if b_in:
            out.append(b)
    return out


def _shoelace2(pts: list[PointNE]) -> float:
    """Twice the signed area (positive counter-clockwise in (n, e))."""
    s = 0.0
    pn, pe = pts[-1]
    for qn, qe in pts:
        s += pn * qe - qn * pe
        pn, pe = qn, qe
    return s


_EMPTY_FOOTPRINT = Footprint((), 0.0, None, math.inf, math.inf)


def footprint(pose: CameraPose, ground_up_m: float, params: ThermalCameraParams) -> Footprint:
    """The image's four corner rays on flat ground, clipped at the horizon and max range.

    Corner rays below the horizon meet the ground; the image part above the horizon is cut
    off (by clipping to rays descending at >= 1e-3 rad, i.e. ground points ~1000 h away),
    and the result is intersected with the disc of ground within ``max_range_m``.
    """
    height_m = -pose.pos_ned_m[2] - ground_up_m
    if height_m <= 0.0 or height_m >= params.max_range_m:
        return _EMPTY_FOOTPRINT
    a = math.tan(0.5 * params.hfov_rad)
    b = math.tan(0.5 * params.vfov_rad)
    cx, cy, cz = camera_rotation(pose.yaw_rad, pose.pitch_rad)
    rays = [
        (
            cx[0] + sa * a * cy[0] + sb * b * cz[0],
            cx[1] + sa * a * cy[1] + sb * b * cz[1],
            cx[2] + sa * a * cy[2] + sb * b * cz[2],
        )
        for sa, sb in ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))
    ]
    clipped = _clip_down(rays, 1e-3)
    if len(clipped) < 3:
        return _EMPTY_FOOTPRINT
    n0, e0 = pose.pos_ned_m[0], pose.pos_ned_m[1]
    pts = [(n0 + height_m * r[0] / r[2], e0 + height_m * r[1] / r[2]) for r in clipped]
    reach_m = math.sqrt(params.max_range_m**2 - height_m**2)
    far = max(math.hypot(p[0] - n0, p[1] - e0) for p in pts)
    if far > reach_m:  # clip to the disc of ground in range (shapely), else exact as is
        disc = shapely.Point(n0, e0).buffer(reach_m, quad_segs=32)
        poly = orient(shapely.Polygon(pts).intersection(disc), sign=1.0)
        if poly.is_empty or not isinstance(poly, shapely.Polygon):
            return _EMPTY_FOOTPRINT
        ring = tuple((float(x), float(y)) for x, y in poly.exterior.coords[:-1])
        area = float(poly.area)
    else:
        area2 = _shoelace2(pts)
        ring = tuple(pts) if area2 >= 0.0 else tuple(reversed(pts))
        area = 0.5 * abs(area2)
    centre = ray_to_ground(pose.pos_ned_m, cx, ground_up_m)
    gsd = ground_sample_distance_m(pose, ground_up_m, params)
    if centre is None or math.isinf(gsd[0]):
        centre = None
    return Footprint(ring, area, centre, gsd[0], gsd[1])


# --- radiometry and detection --------------------------------------------------------------


def band_radiance(temperature_k: FloatArray | float, wavelength_m: float) -> FloatArray:
    """Planck spectral radiance at ``wavelength_m`` up to a constant: 1 / expm1(c2 / (l T))."""
    return 1.0 / np.expm1(PLANCK_C2_M_K / (wavelength_m * np.asarray(temperature_k)))


def brightness_temperature_k(radiance: FloatArray, wavelength_m: float) -> FloatArray:
    """Inverse of :func:`band_radiance`."""
    return PLANCK_C2_M_K / (wavelength_m * np.log1p(1.0 / radiance))


def apparent_temperature_k(
    fill: FloatArray, temperature_k: FloatArray, params: ThermalCameraParams
) -> FloatArray:
    """Brightness temperature of a pixel a fraction ``fill`` (in [0, 1]) covered by fire at T,
    the rest background: radiances mix linearly, temperatures do not. Clipped at saturation."""
    lam = params.band_wavelength_m
    k = PLANCK_C2_M_K / lam
    rad_bg = 1.0 / math.expm1(k / params.background_k)
    rad = rad_bg + np.asarray(fill) * (1.0 / np.expm1(k / np.asarray(temperature_k)) - rad_bg)
    return np.minimum(k / np.log1p(1.0 / rad), params.saturation_k)


def detection_probability(
    hot_area_px: FloatArray, contrast_k: FloatArray, params: ThermalCameraParams
) -> FloatArray:
    """p = sigma((dT - dT50) / s_T) * sigma((log2 A_px - log2 A50) / s_A), sigma logistic.

    A hot spot must be both hot enough against the background (threshold far above NETD)
    and big enough to pass the blob filter; a fire under ~1/4 pixel is rarely seen even if
    its contrast is high. Monotone increasing in both arguments.
    """
    # sigma(x) = (1 + tanh(x / 2)) / 2, with the halvings folded into the scale factors
    area = np.maximum(hot_area_px, 1e-30)
    size = np.tanh(np.log2(area / params.size_50_px) * (0.5 / params.size_spread_log2))
    heat = np.tanh(
        (np.asarray(contrast_k) - params.contrast_50_k) * (0.5 / params.contrast_spread_k)
    )
    return 0.25 * (1.0 + heat) * (1.0 + size)


def flaming_fraction(
    intensity_kw_m: FloatArray, cell_size_m: float, params: ThermalCameraParams
) -> FloatArray:
    """Share of a cell covered by flame: flame depth D = I / I_R (Byram: I = I_R D) times
    a front crossing the cell (length L) over the cell area L^2, i.e. D / L, at most 1."""
    depth_m = np.maximum(intensity_kw_m, 0.0) / params.reaction_intensity_kw_m2
    return np.minimum(depth_m / cell_size_m, 1.0)


def _false_alarm_confidence(
    rng: np.random.Generator, count: int, params: ThermalCameraParams
) -> tuple[FloatArray, FloatArray]:
    """Contrast just over the threshold and a blob just over the size filter."""
    contrast = params.contrast_50_k + rng.exponential(params.contrast_spread_k, count)
    size = params.size_50_px * np.exp2(rng.exponential(params.size_spread_log2, count))
    return contrast, detection_probability(size, contrast, params)


def capture_frame(
    params: ThermalCameraParams,
    pose: CameraPose,
    ground_up_m: float,
    fire: FireField,
    t_s: float,
    rng: np.random.Generator,
) -> ThermalFrame:
    """One detector frame: burning cells in view -> seeded detections, plus false alarms.

    Random draws, in order: one uniform per burning cell in view, a subset choice when
    over ``max_detections_per_frame``, the apparent-temperature noise, a Poisson count of
    false alarms and their pixels and scores. Same generator state -> same frame.
    """
    fp = footprint(pose, ground_up_m, params)
    dets: list[Detection] = []
    height_m = -pose.pos_ned_m[2] - ground_up_m
    if fp.polygon_ne_m:
        n_min, n_max, e_min, e_max = fp.bounds_ne_m
        cells = np.asarray(fire.burning_cells_in(n_min, n_max, e_min, e_max, t_s))
        if cells.size:
            dets.extend(_fire_detections(params, pose, height_m, cells, fire.cell_size_m, rng))
    count = int(rng.poisson(params.false_alarms_per_frame))
    if count and fp.polygon_ne_m:
        dets.extend(_false_alarms(params, pose, ground_up_m, count, rng))
    return ThermalFrame(t_s, tuple(dets), fp)


def _fire_detections(
    params: ThermalCameraParams,
    pose: CameraPose,
    height_m: float,
    cells: FloatArray,
    cell_size_m: float,
    rng: np.random.Generator,
) -> list[Detection]:
    cx, cy, cz = camera_rotation(pose.yaw_rad, pose.pitch_rad)
    h = height_m
    rot = np.array([[cx[0], cy[0], cz[0]], [cx[1], cy[1], cz[1]]])
    cam = (cells[:, :2] - pose.pos_ned_m[:2]) @ rot + (cx[2] * h, cy[2] * h, cz[2] * h)
    xc = cam[:, 0]
    front = np.flatnonzero(xc > 1e-6)
    if front.size == 0:
        return []
    cam = cam[front]
    xs = cam[:, 0]
    u = 0.5 * params.width_px + params.fx_px * cam[:, 1] / xs
    v = 0.5 * params.height_px + params.fy_px * cam[:, 2] / xs
    r2 = (cam * cam).sum(axis=1)
    inside = np.flatnonzero(
        (u >= 0.0)
        & (u < params.width_px)
        & (v >= 0.0)
        & (v < params.height_px)
        & (r2 <= params.max_range_m**2)
    )
    if inside.size == 0:
        return []
    idx = front[inside]
    u, v, xi = u[inside], v[inside], xs[inside]
    # A flat patch of area A at depth x_c along the axis covers A h fx fy / x_c^3 pixels
    # (solid angle A cos(incidence) / r^2 over the off-axis pixel solid angle cos^3 / (fx fy)).
    hot_m2 = flaming_fraction(cells[idx, 2], cell_size_m, params) * cell_size_m**2
    hot_px = hot_m2 * height_m * params.fx_px * params.fy_px / (xi * xi * xi)
    t_app = apparent_temperature_k(np.minimum(hot_px, 1.0), cells[idx, 3], params)
    p = detection_probability(hot_px, t_app - params.background_k, params)
    hit = np.flatnonzero(rng.random(idx.size) < p)
    if hit.size > params.max_detections_per_frame:
        keep = np.argsort(rng.random(hit.size))[: params.max_detections_per_frame]
        hit = hit[np.sort(keep)]
    noise = rng.normal(0.0, params.netd_k, hit.size)
    sel = idx[hit]
    cols = zip(
        u[hit].tolist(),
        v[hit].tolist(),
        (t_app[hit] + noise).tolist(),
        p[hit].tolist(),
        cells[sel, 0].tolist(),
        cells[sel, 1].tolist(),
        strict=True,
    )
    return [Detection(uu, vv, tt, pp, False, nn, ee) for uu, vv, tt, pp, nn, ee in cols]


def _false_alarms(
    params: ThermalCameraParams,
    pose: CameraPose,
    ground_up_m: float,
    count: int,
    rng: np.random.Generator,
) -> list[Detection]:
    """Hot spots of unburnt ground (sun-warmed rock, a vehicle) at uniformly random pixels.

    Pixels that see sky or ground beyond max range are dropped, so a frame seeing less
    ground has proportionally fewer false alarms.
    """
    us = rng.uniform(0.0, params.width_px, count)
    vs = rng.uniform(0.0, params.height_px, count)
    contrast, conf = _false_alarm_confidence(rng, count, params)
    out: list[Detection] = []
    p = pose.pos_ned_m
    for i in range(count):
        g = pixel_to_ground(float(us[i]), float(vs[i]), params, pose, ground_up_m)
        if g is None:
            continue
        r2 = (g[0] - p[0]) ** 2 + (g[1] - p[1]) ** 2 + (p[2] + ground_up_m) ** 2
        if r2 > params.max_range_m**2:
            continue
        out.append(
            Detection(
                float(us[i]),
                float(vs[i]),
                params.background_k + float(contrast[i]),
                float(conf[i]),
                True,
                g[0],
                g[1],
            )
        )
    return out


@dataclass(frozen=True, slots=True)
class HotSpotTruth:
    """What one hot spot of a measured frame really is: a row of detections_truth.csv,
    keyed by the frame's time and the hot spot's index in it (as the stack's
    detections.csv is), for scoring only."""

    time_s: float
    hot_spot: int
    false_alarm: bool
    true_n_m: float
    """The ground point the hot spot really is at (fire cell centre or false-alarm spot)."""
    true_e_m: float


TRUTH_COLUMNS = ("time_s", "hot_spot", "false_alarm", "true_n_m", "true_e_m")


def split_frame(
    frame: ThermalFrame, time_us: int, gimbal: GimbalAttitude
) -> tuple[CameraFrame, tuple[HotSpotTruth, ...]]:
    """The measurement the stack gets (no truth) and the truth rows the simulator logs."""
    spots = tuple(HotSpot(d.u_px, d.v_px, d.temperature_k, d.confidence) for d in frame.detections)
    truth = tuple(
        HotSpotTruth(frame.time_s, i, d.false_alarm, d.true_n_m, d.true_e_m)
        for i, d in enumerate(frame.detections)
    )
    return CameraFrame(time_us, gimbal, spots), truth


def save_truth_csv(path: Path | str, rows: Iterable[HotSpotTruth]) -> Path:
    """Write detections_truth.csv: header :data:`TRUTH_COLUMNS`, floats at full precision,
    ``false_alarm`` as 0/1."""
    out = Path(path)
    with out.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(TRUTH_COLUMNS)
        for r in rows:
            w.writerow(
                [repr(r.time_s), r.hot_spot, int(r.false_alarm), repr(r.true_n_m), repr(r.true_e_m)]
            )
    return out


def load_truth_csv(path: Path | str) -> list[HotSpotTruth]:
    """Read back a file written by :func:`save_truth_csv`."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        return [
            HotSpotTruth(
                float(row["time_s"]),
                int(row["hot_spot"]),
                row["false_alarm"] == "1",
                float(row["true_n_m"]),
                float(row["true_e_m"]),
            )
            for row in csv.DictReader(fh)
        ]


class ThermalCamera:
    """The camera with its own generator; ``capture`` (or ``measure``) once per
    ``frame_interval_us``."""

    __slots__ = ("params", "rng")

    def __init__(self, params: ThermalCameraParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng

    def capture(
        self, t_s: float, pose: CameraPose, ground_up_m: float, fire: FireField
    ) -> ThermalFrame:
        return capture_frame(self.params, pose, ground_up_m, fire, t_s, self.rng)

    def measure(
        self,
        time_us: int,
        pose: CameraPose,
        ground_up_m: float,
        fire: FireField,
        gimbal: GimbalAttitude,
    ) -> tuple[CameraFrame, tuple[HotSpotTruth, ...]]:
        """One frame as the stack receives it, and its truth (see :func:`split_frame`)."""
        frame = capture_frame(self.params, pose, ground_up_m, fire, time_us * 1e-6, self.rng)
        return split_frame(frame, time_us, gimbal)


def camera_pose(
    pos_ned_m: Vec3, vehicle_yaw_rad: float, gimbal_yaw_rad: float, gimbal_pitch_rad: float
) -> CameraPose:
    """Pose of a camera on an earth-stabilised gimbal at the vehicle's position (the
    ~10 cm lever arm is neglected): yaw = vehicle yaw + gimbal yaw, pitch = gimbal pitch."""
    yaw = (vehicle_yaw_rad + gimbal_yaw_rad + math.pi) % (2.0 * math.pi) - math.pi
    return CameraPose(pos_ned_m, yaw, gimbal_pitch_rad)
