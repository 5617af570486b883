"""``hexsitl campaign``'s spec: a TOML file read, validated and expanded into its run matrix.

Everything is checked here, before any run starts: a bad field ends the campaign with one
:class:`~autopilot.lib.config_error.ConfigError` naming it (``params.MPC_XY_CRUISE: ...``,
``missions[1].plan: no such file ...``). The matrix is scenarios x missions x parameter
combinations x winds x GNSS variations x failures x seeds, in that nesting order; each cell
is a :class:`RunSpec`, a plain picklable value that a pool process or a Ray task flies
without reading the spec again. Fields: docs/campaigns.md.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import shlex
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.lib.config_error import ConfigError

MAX_RUNS = 100_000
"""A matrix larger than this is refused (a typo in a list, not a campaign)."""
DEFAULT_MAX_SIM_S = 1800.0
_TOP_KEYS = {"campaign", "missions", "params", "winds", "gnss", "failures"}
_CAMPAIGN_KEYS = {"name", "seed", "seeds", "max_sim_s", "worst", "scenarios"}
_WIND_KEYS = {"name", "speed_m_s", "from_deg", "turbulence", "gust_m_s", "gust_interval_s"}
_GNSS_KEYS = {"name", "constellations", "outages_s"}
_FAILURE_KEYS = {"name", "unit", "instance", "type", "at_s", "until_s"}
_FAILURE_TYPES = ("ok", "off", "stuck", "garbage", "wrong", "slow", "delayed", "intermittent")
"""MAVLink FAILURE_TYPE by index (autopilot/commander/failure_injection.py's names)."""


@dataclass(frozen=True, slots=True)
class FaultEvent:
    """A failure the simulator puts in force at ``at_us`` (MAVLink FAILURE_UNIT / TYPE)."""

    at_us: int
    unit: int
    failure_type: int
    instance: int


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One run of the matrix: all a worker needs to fly and score it."""

    run_id: str
    """Hash of everything that fixes the run's result (labels, values, file contents)."""
    index: int
    """Position in the matrix (the table's order)."""
    labels: tuple[tuple[str, str], ...]
    """(axis, label) of each matrix axis: scenario, mission, params, wind, gnss, failure."""
    seed_index: int
    vehicle_seed: int
    scenario_path: str
    plan_path: str
    params: tuple[tuple[str, float], ...]
    wind: tuple[tuple[str, Any], ...] | None
    """Scenario ``[wind]`` fields replacing the scenario's wind (None: keep it)."""
    constellations: tuple[str, ...] | None
    events: tuple[FaultEvent, ...]
    max_sim_s: float
    out_dir: str
    """The campaign's output directory (the run's logs go to runs/<run_id>/log)."""

    @property
    def run_dir(self) -> Path:
        return Path(self.out_dir) / "runs" / self.run_id


@dataclass(frozen=True, slots=True)
class CampaignSpec:
    name: str
    seed: int
    worst: int
    runs: tuple[RunSpec, ...]


# ----------------------------------------------------------------------------- helpers


def _fail(field: str, what: str) -> ConfigError:
    return ConfigError(f"{field}: {what}")


def _unknown_keys(table: dict[str, Any], allowed: set[str], where: str) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        name = f"{where}.{extra[0]}" if where else extra[0]
        raise _fail(name, f"unknown field (allowed: {', '.join(sorted(allowed))})")


def _table(value: object, field: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise _fail(field, "expected a table")
    return value


def _tables(data: dict[str, Any], key: str) -> list[dict[str, Any]]:
    raw = data.get(key)
    if raw is None:
        return []
    if not isinstance(raw, list) or not raw or not all(isinstance(t, dict) for t in raw):
        raise _fail(key, f"expected one or more [[{key}]] tables")
    return raw


def _int(table: dict[str, Any], key: str, field: str, default: int, lo: int, hi: int) -> int:
    v = table.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise _fail(field, f"expected an integer in {lo}..{hi}, got {v!r}")
    return v


def _number(v: object, field: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _fail(field, f"expected a number, got {v!r}")
    if not lo <= float(v) <= hi:
        raise _fail(field, f"{v!r} out of range {lo:g}..{hi:g}")
    return float(v)


def _names(entries: list[dict[str, Any]], key: str) -> list[str]:
    names: list[str] = []
    for i, t in enumerate(entries):
        n = t.get("name", f"{key}{i}")
        if not isinstance(n, str) or not n.strip():
            raise _fail(f"{key}[{i}].name", f"expected a non-empty string, got {n!r}")
        if n in names:
            raise _fail(f"{key}[{i}].name", f"{n!r} is used twice")
        names.append(n)
    return names


def file_digest(path: Path) -> str:
    """sha256 of a file's bytes: a run's id changes when its plan or scenario does."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def vehicle_seed(spec_seed: int, seed_index: int) -> int:
    """The vehicle seed of seed index ``i``: the same in every cell of the matrix (a paired
    comparison: variants differ in what the spec varies, not in their noise draws)."""
    return int(np.random.SeedSequence([spec_seed, seed_index]).generate_state(1)[0])


# ----------------------------------------------------------------------------- axes


def _scenarios(camp: dict[str, Any], base: Path) -> list[tuple[str, Path]]:
    from sim.world import ScenarioError, load_scenario, resolve_scenario

    raw = camp.get("scenarios", ["open_field"])
    if not isinstance(raw, list) or not raw or not all(isinstance(s, str) for s in raw):
        raise _fail("campaign.scenarios", "expected a non-empty list of names or paths")
    out: list[tuple[str, Path]] = []
    for i, name in enumerate(raw):
        field = f"campaign.scenarios[{i}]"
        local = base / name
        try:
            path = resolve_scenario(local if local.is_file() else name)
            if not path.is_file():
                raise _fail(field, f"no such scenario file {name}")
            load_scenario(path)
        except ScenarioError as exc:
            raise _fail(field, str(exc)) from None
        label = Path(name).stem if name.endswith(".toml") else name
        if label in (lb for lb, _ in out):
            raise _fail(field, f"{name!r} is listed twice")
        out.append((label, path.resolve()))
    return out


def _survey_plan(table: dict[str, Any], field: str, scenario: Path, dst: Path) -> Path:
    """Write the mission ``hexsitl plan survey`` makes of ``table`` (its options without
    the dashes, e.g. ``{pattern = "lawnmower", polygon = "20,-20;...", alt = 15}``)."""
    import argparse
    import contextlib
    import io

    from autopilot.tools import survey_tool

    words: list[str] = []
    for key, value in table.items():
        opt = "--" + key.replace("_", "-")
        if value is True:
            words.append(opt)
        elif isinstance(value, str | int | float) and not isinstance(value, bool):
            words.append(f"{opt}={value}")
        else:
            raise _fail(f"{field}.{key}", f"expected a string, a number or true, got {value!r}")
    words += [f"--scenario={scenario}", f"--out={dst}"]
    parser = argparse.ArgumentParser(prog="survey", add_help=False, exit_on_error=False)
    survey_tool.add_arguments(parser)
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            args = parser.parse_args(words)
    except (argparse.ArgumentError, SystemExit) as exc:
        raise _fail(field, f"bad survey options {shlex.join(words[:-2])}: {exc}") from None
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        survey_tool.write_plan(dst, survey_tool.plan_survey(args), fence=not args.no_fence)
    except ConfigError as exc:
        raise _fail(field, str(exc)) from None
    return dst


def _missions(
    data: dict[str, Any], base: Path, scenarios: list[tuple[str, Path]], out_dir: Path
) -> list[tuple[str, dict[str, Path]]]:
    """(label, {scenario label: .plan path}): a survey is generated for each scenario."""
    from autopilot.sitl.qgc_plan import PlanError, load_plan

    entries = _tables(data, "missions")
    if not entries:
        raise _fail("missions", "missing: give at least one [[missions]] with plan or survey")
    names = _names(entries, "missions")
    out: list[tuple[str, dict[str, Path]]] = []
    for i, (t, name) in enumerate(zip(entries, names, strict=True)):
        field = f"missions[{i}]"
        _unknown_keys(t, {"name", "plan", "survey"}, field)
        if ("plan" in t) == ("survey" in t):
            raise _fail(field, "give exactly one of plan (a .plan file) or survey (a table)")
        paths: dict[str, Path] = {}
        if "plan" in t:
            raw = t["plan"]
            if not isinstance(raw, str):
                raise _fail(f"{field}.plan", f"expected a path, got {raw!r}")
            path = (base / raw).resolve()
            if not path.is_file():
                raise _fail(f"{field}.plan", f"no such file {path}")
            try:
                load_plan(path)
            except (PlanError, OSError, ValueError) as exc:
                raise _fail(f"{field}.plan", str(exc)) from None
            paths = {label: path for label, _ in scenarios}
        else:
            table = _table(t["survey"], f"{field}.survey")
            for label, sc_path in scenarios:
                dst = out_dir / "missions" / f"{name}__{label}.plan"
                paths[label] = _survey_plan(table, f"{field}.survey", sc_path, dst).resolve()
        out.append((name, paths))
    return out


def _param_sets(data: dict[str, Any]) -> list[tuple[str, tuple[tuple[str, float], ...]]]:
    """Every combination of the ``[params]`` lists, each value checked by the registry."""
    from autopilot.params.registry import ParamError, default_store

    table = _table(data.get("params", {}), "params")
    store = default_store()
    axes: list[list[tuple[str, float]]] = []
    for name, values in table.items():
        field = f"params.{name}"
        if name not in store:
            raise _fail(field, "no such parameter (see docs/parameters.md)")
        vals = values if isinstance(values, list) else [values]
        if not vals:
            raise _fail(field, "expected a non-empty list of values")
        axis: list[tuple[str, float]] = []
        for v in vals:
            x = _number(v, field)
            try:
                store.set(name, x)
            except ParamError as exc:
                raise _fail(field, str(exc).removeprefix(f"{name}: ")) from None
            axis.append((name, x))
        axes.append(axis)
    combos = list(itertools.product(*axes))
    return [(",".join(f"{n}={v:g}" for n, v in c) or "defaults", tuple(c)) for c in combos]


def _winds(data: dict[str, Any]) -> list[tuple[str, tuple[tuple[str, Any], ...] | None]]:
    from sim.world import ScenarioError, scenario_from_mapping

    entries = _tables(data, "winds")
    if not entries:
        return [("scenario", None)]
    out: list[tuple[str, tuple[tuple[str, Any], ...] | None]] = []
    for i, (t, name) in enumerate(zip(entries, _names(entries, "winds"), strict=True)):
        _unknown_keys(t, _WIND_KEYS, f"winds[{i}]")
        fields = {k: v for k, v in t.items() if k != "name"}
        try:  # the scenario file's own [wind] validation
            scenario_from_mapping(
                {"home": {"lat_deg": 0.0, "lon_deg": 0.0, "alt_m": 0.0}, "wind": fields}
            )
        except ScenarioError as exc:
            raise ConfigError(f"winds[{i}].{str(exc).removeprefix('wind.')}") from None
        out.append((name, tuple(sorted(fields.items())) if fields else None))
    return out


def _gnss(
    data: dict[str, Any], max_sim_s: float
) -> list[tuple[str, tuple[str, ...] | None, tuple[FaultEvent, ...]]]:
    from autopilot.msg.fault import FAILURE_UNIT_SENSOR_GPS
    from sim.world import GNSS_SYSTEMS

    entries = _tables(data, "gnss")
    if not entries:
        return [("scenario", None, ())]
    out: list[tuple[str, tuple[str, ...] | None, tuple[FaultEvent, ...]]] = []
    for i, (t, name) in enumerate(zip(entries, _names(entries, "gnss"), strict=True)):
        field = f"gnss[{i}]"
        _unknown_keys(t, _GNSS_KEYS, field)
        cons: tuple[str, ...] | None = None
        if "constellations" in t:
            raw = t["constellations"]
            if (
                not isinstance(raw, list)
                or not raw
                or any(c not in GNSS_SYSTEMS for c in raw)
                or len(set(raw)) != len(raw)
            ):
                raise _fail(
                    f"{field}.constellations",
                    f"expected distinct names of {', '.join(GNSS_SYSTEMS)}, got {raw!r}",
                )
            cons = tuple(sorted(raw, key=GNSS_SYSTEMS.index))
        events: list[FaultEvent] = []
        windows = t.get("outages_s", [])
        if not isinstance(windows, list):
            raise _fail(f"{field}.outages_s", "expected a list of [start_s, end_s] pairs")
        for j, w in enumerate(windows):
            wf = f"{field}.outages_s[{j}]"
            if not isinstance(w, list) or len(w) != 2:
                raise _fail(wf, f"expected [start_s, end_s], got {w!r}")
            a = _number(w[0], wf, 0.0, max_sim_s)
            b = _number(w[1], wf, a, math.inf)
            if b <= a:
                raise _fail(wf, "the outage must end after it starts")
            events.append(FaultEvent(round(a * 1e6), FAILURE_UNIT_SENSOR_GPS, 1, 0))
            events.append(FaultEvent(round(b * 1e6), FAILURE_UNIT_SENSOR_GPS, 0, 0))
        out.append((name, cons, tuple(events)))
    return out


def _failures(data: dict[str, Any], max_sim_s: float) -> list[tuple[str, tuple[FaultEvent, ...]]]:
    from autopilot.commander.failure_injection import UNIT_NAME
    from sim.fault_injector import can_produce

    entries = _tables(data, "failures")
    if not entries:
        return [("none", ())]
    by_name = {v: k for k, v in UNIT_NAME.items()}
    out: list[tuple[str, tuple[FaultEvent, ...]]] = []
    for i, (t, name) in enumerate(zip(entries, _names(entries, "failures"), strict=True)):
        field = f"failures[{i}]"
        _unknown_keys(t, _FAILURE_KEYS, field)
        if "unit" not in t:
            out.append((name, ()))  # a "no failure" cell
            continue
        unit_name = t["unit"]
        if unit_name not in by_name:
            raise _fail(f"{field}.unit", f"expected one of {', '.join(by_name)}, got {unit_name!r}")
        kind = t.get("type", "off")
        if kind not in _FAILURE_TYPES[1:]:
            raise _fail(f"{field}.type", f"expected one of {', '.join(_FAILURE_TYPES[1:])}")
        unit, ftype = by_name[unit_name], _FAILURE_TYPES.index(kind)
        inst = _int(t, "instance", f"{field}.instance", 0, 0, 255)
        if not can_produce(unit, ftype, inst):
            raise _fail(field, f"{unit_name} {kind} (instance {inst}) is not simulated")
        if "at_s" not in t:
            raise _fail(f"{field}.at_s", "missing: the sim time of the failure")
        at = _number(t["at_s"], f"{field}.at_s", 0.0, max_sim_s)
        events = [FaultEvent(round(at * 1e6), unit, ftype, inst)]
        if "until_s" in t:
            until = _number(t["until_s"], f"{field}.until_s", at, math.inf)
            events.append(FaultEvent(round(until * 1e6), unit, 0, inst))
        out.append((name, tuple(events)))
    return out


# ----------------------------------------------------------------------------- the spec


def load_spec(path: Path, out_dir: Path) -> CampaignSpec:
    """Read and validate ``path`` and expand its matrix (surveys are written to
    ``out_dir/missions``); any problem raises ConfigError naming the field."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise _fail("SPEC", f"cannot read {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise _fail("SPEC", f"{path} is not TOML: {exc}") from None
    except UnicodeDecodeError:
        raise _fail("SPEC", f"{path} is not UTF-8 text") from None
    _unknown_keys(data, _TOP_KEYS, "")
    camp = _table(data.get("campaign", {}), "campaign")
    _unknown_keys(camp, _CAMPAIGN_KEYS, "campaign")
    name = camp.get("name", path.stem)
    if not isinstance(name, str):
        raise _fail("campaign.name", f"expected a string, got {name!r}")
    seed = _int(camp, "seed", "campaign.seed", 0, 0, 2**63 - 1)
    n_seeds = _int(camp, "seeds", "campaign.seeds", 1, 1, 10_000)
    worst = _int(camp, "worst", "campaign.worst", 5, 0, 1000)
    max_sim_s = _number(camp.get("max_sim_s", DEFAULT_MAX_SIM_S), "campaign.max_sim_s", 1, 86400)
    base = path.resolve().parent
    scenarios = _scenarios(camp, base)
    missions = _missions(data, base, scenarios, out_dir)
    params = _param_sets(data)
    winds = _winds(data)
    gnss = _gnss(data, max_sim_s)
    failures = _failures(data, max_sim_s)
    n = len(scenarios) * len(missions) * len(params) * len(winds) * len(gnss)
    n *= len(failures) * n_seeds
    if n > MAX_RUNS:
        raise _fail("SPEC", f"{n} runs exceed the limit of {MAX_RUNS}")
    digests: dict[Path, str] = {}

    def digest(p: Path) -> str:
        if p not in digests:
            digests[p] = file_digest(p)
        return digests[p]

    runs: list[RunSpec] = []
    cells = itertools.product(scenarios, missions, params, winds, gnss, failures, range(n_seeds))
    for (sc, sc_path), (m, plans), (pl, pv), (wl, wv), (gl, cons, gev), (fl, fev), k in cells:
        plan = plans[sc]
        labels = (
            ("scenario", sc),
            ("mission", m),
            ("params", pl),
            ("wind", wl),
            ("gnss", gl),
            ("failure", fl),
        )
        events = tuple(sorted(gev + fev, key=lambda e: e.at_us))
        vseed = vehicle_seed(seed, k)
        key = {
            "labels": labels,
            "seed": [seed, k, vseed],
            "scenario": digest(sc_path),
            "plan": digest(plan),
            "params": pv,
            "wind": wv,
            "constellations": cons,
            "events": [(e.at_us, e.unit, e.failure_type, e.instance) for e in events],
            "max_sim_s": max_sim_s,
        }
        run_id = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
        runs.append(
            RunSpec(
                run_id,
                len(runs),
                labels,
                k,
                vseed,
                str(sc_path),
                str(plan),
                pv,
                wv,
                cons,
                events,
                max_sim_s,
                str(out_dir),
            )
        )
    return CampaignSpec(name, seed, worst, tuple(runs))
