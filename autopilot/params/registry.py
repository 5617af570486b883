"""The one parameter registry: typed definitions and the store the whole stack reads.

Every tunable is a :class:`ParamDef` (PX4's name where PX4 has the same meaning). The MAVLink
parameter protocol, parameter files and ``docs/parameters.md`` all read the same registry.
Modules declare their own ``PARAMS`` tuple; :func:`all_param_defs` collects them.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Final

MAX_NAME_LEN: Final = 16


@dataclass(frozen=True, slots=True)
class ParamDef:
    """One typed parameter: what it is, its range and unit, and a one-line doc."""

    name: str
    default: float
    min: float
    max: float
    unit: str
    doc: str
    is_int: bool = False

    def __post_init__(self) -> None:
        if not self.name or len(self.name) > MAX_NAME_LEN:
            raise ValueError(f"param name {self.name!r} must be 1..{MAX_NAME_LEN} chars")
        if not (self.min <= self.default <= self.max):
            raise ValueError(f"param {self.name}: default {self.default} outside range")


class ParamError(ValueError):
    """A parameter name or value that the registry refuses (names the parameter)."""


class ParamStore:
    """Current values of all parameters, in a stable order (the MAVLink param_index).

    ``set`` clamps nothing silently: a value outside [min, max] or a non-finite value is
    refused with :class:`ParamError`, so the caller can report the stored value back.
    """

    def __init__(self, defs: Iterable[ParamDef]) -> None:
        self._defs: dict[str, ParamDef] = {}
        for d in defs:
            if d.name in self._defs:
                raise ValueError(f"duplicate parameter {d.name}")
            self._defs[d.name] = d
        self._names: list[str] = sorted(self._defs)
        self._index = {n: i for i, n in enumerate(self._names)}
        self._values: dict[str, float] = {n: float(d.default) for n, d in self._defs.items()}
        self._listeners: list[Callable[[str, float], None]] = []

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._defs

    def names(self) -> list[str]:
        return list(self._names)

    def definition(self, name: str) -> ParamDef:
        try:
            return self._defs[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name}") from None

    def index_of(self, name: str) -> int:
        return self._index[self.definition(name).name]

    def name_at(self, index: int) -> str:
        if not 0 <= index < len(self._names):
            raise ParamError(f"parameter index {index} out of range")
        return self._names[index]

    def get(self, name: str) -> float:
        try:
            return self._values[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name}") from None

    def get_int(self, name: str) -> int:
        return round(self.get(name))

    def set(self, name: str, value: float) -> float:
        """Store ``value`` (rounded for integer params) and return what is stored."""
        d = self.definition(name)
        v = float(value)
        if not math.isfinite(v):
            raise ParamError(f"{name}: value {value!r} is not finite")
        if d.is_int:
            v = float(round(v))
        if not (d.min <= v <= d.max):
            raise ParamError(f"{name}: value {v:g} outside [{d.min:g}, {d.max:g}] {d.unit}")
        if v != self._values[name]:
            self._values[name] = v
            for cb in self._listeners:
                cb(name, v)
        return v

    def on_change(self, callback: Callable[[str, float], None]) -> None:
        """Call ``callback(name, value)`` after every change (controllers re-read gains)."""
        self._listeners.append(callback)

    def load_file(self, path: Path) -> None:
        """Apply a parameter file: TOML ``NAME = value`` or QGC/MAVProxy ``NAME value`` lines.

        The whole file is validated before anything is applied, so a bad file changes nothing.
        """
        try:
            text = Path(path).read_bytes().decode("utf-8")
        except OSError as exc:
            raise ParamError(f"{path}: {exc.strerror or exc}") from None
        except UnicodeDecodeError:
            raise ParamError(f"{path}: not a text file (invalid UTF-8)") from None
        pairs: list[tuple[str, float]] = []
        if path.suffix == ".toml":
            try:
                data = tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                raise ParamError(f"{path}: {exc}") from None
            for k, v in data.items():
                if isinstance(v, bool) or not isinstance(v, int | float):
                    raise ParamError(f"{path}: {k} must be a number")
                pairs.append((k, float(v)))
        else:
            for lineno, raw in enumerate(text.splitlines(), 1):
                line = raw.split("#", 1)[0].strip()
                if not line:
                    continue
                parts = line.replace(",", " ").split()
                # QGC format: sysid compid name value type; MAVProxy format: name value
                name, val = (parts[2], parts[3]) if len(parts) >= 5 else (parts[0], parts[-1])
                try:
                    pairs.append((name, float(val)))
                except ValueError:
                    raise ParamError(f"{path}:{lineno}: {name}: {val!r} is not a number") from None
        self.set_many(pairs, str(path))

    def set_many(self, pairs: Iterable[tuple[str, float]], source: str) -> None:
        """Set every (name, value), all checked first so that a bad one changes nothing;
        errors name ``source`` (a file, a table in one)."""
        pairs = list(pairs)
        for name, v in pairs:
            try:
                d = self.definition(name)
            except ParamError as exc:
                raise ParamError(f"{source}: {exc}") from None
            if not (d.min <= v <= d.max) or not math.isfinite(v):
                raise ParamError(f"{source}: {name}: value {v:g} outside [{d.min:g}, {d.max:g}]")
        for name, v in pairs:
            self.set(name, v)


def all_param_defs() -> list[ParamDef]:
    """Every parameter of the stack, gathered from the modules that own them."""
    from autopilot.params import groups as param_groups

    return param_groups.collect()


def default_store() -> ParamStore:
    return ParamStore(all_param_defs())


def markdown_reference(defs: Iterable[ParamDef]) -> str:
    """The parameter reference as a Markdown table (docs/parameters.md)."""
    lines = [
        "# Parameter reference",
        "",
        "Generated by `hexsitl params` from the one registry (`autopilot/params/registry.py`).",
        "Names follow PX4 wherever PX4 has a parameter with the same meaning.",
        "",
        "| name | default | min | max | unit | type | description |",
        "|---|---|---|---|---|---|---|",
    ]
    for d in sorted(defs, key=lambda d: d.name):
        t = "INT32" if d.is_int else "FLOAT"
        lines.append(
            f"| `{d.name}` | {d.default:g} | {d.min:g} | {d.max:g} | {d.unit} | {t} | {d.doc} |"
        )
    return "\n".join(lines) + "\n"
