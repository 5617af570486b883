"""Every malformed file or flag of ``hexsitl`` ends in one stderr line naming the file and
the field, exit status 2, never a traceback (issue 11, item 6).

Run in-process (an escaping exception fails the test as a traceback would); one case runs
the real console entry in a subprocess to prove the same on the wire.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from autopilot.sitl.cli import main

GOOD_PLAN = (
    '{"fileType": "Plan", "mission": {"items": [{"type": "SimpleItem", "command": 22,'
    ' "frame": 3, "params": [0, 0, 0, null, 45.0, 7.6, 10]}]}}'
)

Files = dict[str, Path]


def _files(tmp: Path) -> Files:
    def put(name: str, data: str | bytes) -> Path:
        p = tmp / name
        if isinstance(data, bytes):
            p.write_bytes(data)
        else:
            p.write_text(data)
        return p

    return {
        "bad_toml": put("bad.toml", "wind = [1,"),
        "bad_field": put("field.toml", "seed = -3\n[home]\nlat_deg = 45.0\nlon_deg = 7.6\n"),
        "junk": put("junk.bin", b"\x00\xff\xfe\x80"),
        "veh_field": put("veh.toml", 'mass_kg = "heavy"\n'),
        "veh_params": put("vehp.toml", '[params]\nMPC_XY_P = "x"\n'),
        "params_txt": put("p.params", "MPC_XY_P abc\n"),
        "params_range": put("r.params", "MPC_XY_P 1e9\n"),
        "plan_str_param": put("s.plan", GOOD_PLAN.replace("45.0", '"abc"')),
        "plan_items": put("i.plan", '{"fileType": "Plan", "mission": {"items": {"a": 1}}}'),
        "plan_list": put("l.plan", "[1, 2, 3]"),
        "plan_frame": put("f.plan", GOOD_PLAN.replace('"frame": 3', '"frame": "three"')),
        "plan_junk": put("j.plan", b"\x89PNG\r\n\x1a\n\x00\x00"),
        "plan_cmd": put("c.plan", GOOD_PLAN.replace('"command": 22', '"command": 9999')),
        "a_file": put("afile", "x"),
    }


RUN = ["run", "--speedup", "max", "--exit-after", "0.1", "--no-gcs-link"]

# (argv from the files, what the line must contain: the flag, the file, the field)
CASES: list[tuple[str, Callable[[Files], list[str]], list[str]]] = [
    ("scenario bad TOML", lambda f: [*RUN, "--scenario", str(f["bad_toml"])],
     ["--scenario", "bad.toml", "end of document"]),
    ("scenario bad field", lambda f: [*RUN, "--scenario", str(f["bad_field"])],
     ["--scenario", "field.toml", "seed"]),
    ("scenario binary", lambda f: [*RUN, "--scenario", str(f["junk"])],
     ["--scenario", "junk.bin", "UTF-8"]),
    ("vehicle bad field", lambda f: [*RUN, "--vehicle", str(f["veh_field"])],
     ["--vehicle", "veh.toml", "mass_kg"]),
    ("vehicle bad param", lambda f: [*RUN, "--vehicle", str(f["veh_params"])],
     ["--vehicle", "vehp.toml", "params.MPC_XY_P"]),
    ("vehicle binary", lambda f: [*RUN, "--vehicle", str(f["junk"])], ["--vehicle", "junk.bin"]),
    ("params not a number", lambda f: [*RUN, "--params", str(f["params_txt"])],
     ["--params", "p.params", "MPC_XY_P"]),
    ("params out of range", lambda f: [*RUN, "--params", str(f["params_range"])],
     ["--params", "r.params", "MPC_XY_P"]),
    ("params binary", lambda f: [*RUN, "--params", str(f["junk"])],
     ["--params", "junk.bin", "UTF-8"]),
    ("plan string param", lambda f: [*RUN, "--mission", str(f["plan_str_param"])],
     ["--mission", "s.plan", "mission.items[0].params[4]: expected a number, got 'abc'"]),
    ("plan items not a list", lambda f: [*RUN, "--mission", str(f["plan_items"])],
     ["--mission", "i.plan", "mission.items: expected a list"]),
    ("plan top-level list", lambda f: [*RUN, "--mission", str(f["plan_list"])],
     ["--mission", "l.plan", "top level: expected an object"]),
    ("plan non-numeric frame", lambda f: [*RUN, "--mission", str(f["plan_frame"])],
     ["--mission", "f.plan", "mission.items[0].frame"]),
    ("plan unsupported command", lambda f: [*RUN, "--mission", str(f["plan_cmd"])],
     ["--mission", "c.plan", "mission item 0: command 9999 refused (UNSUPPORTED)"]),
    ("plan binary junk", lambda f: [*RUN, "--mission", str(f["plan_junk"])],
     ["--mission", "j.plan", "UTF-8"]),
    ("log dir is a file", lambda f: [*RUN, "--log-dir", str(f["a_file"])],
     ["--log-dir", "afile", "not a directory"]),
    ("log dir under a file", lambda f: [*RUN, "--log-dir", str(f["a_file"] / "logs")],
     ["--log-dir", "afile/logs", "cannot write"]),
    ("log dir under /proc", lambda f: [*RUN, "--log-dir", "/proc/hexsitl-logs"],
     ["--log-dir", "/proc/hexsitl-logs", "cannot write"]),
    ("log dir in /proc/self", lambda f: [*RUN, "--log-dir", "/proc/self"],
     ["--log-dir", "/proc/self", "cannot write"]),
    ("speedup word", lambda f: ["run", "--speedup", "fast"], ["--speedup", "'fast'"]),
    ("bind not an address", lambda f: ["run", "--bind", "1.2.3"], ["--bind", "'1.2.3'"]),
    ("bind a host name", lambda f: ["run", "--bind", "example.org"], ["--bind", "IPv4"]),
    ("speedup NaN", lambda f: ["run", "--speedup", "nan"], ["--speedup", "nan"]),
    ("speedup zero", lambda f: ["run", "--speedup", "0"], ["--speedup", "out of range"]),
    ("speedup negative", lambda f: ["run", "--speedup", "-5"], ["--speedup", "out of range"]),
    ("exit-after NaN", lambda f: ["run", "--exit-after", "nan"], ["--exit-after", "finite"]),
    ("exit-after inf", lambda f: ["run", "--exit-after", "inf"], ["--exit-after", "finite"]),
    ("exit-after word", lambda f: ["run", "--exit-after", "soon"], ["--exit-after", "'soon'"]),
    ("seed word", lambda f: ["run", "--seed", "abc"], ["--seed", "'abc'"]),
    ("home two numbers", lambda f: ["run", "--home", "45,7"], ["--home", "LAT,LON,ALT_M"]),
    ("home NaN", lambda f: ["run", "--home", "nan,7,0"], ["--home", "out of range"]),
    ("instance too big", lambda f: ["run", "--instance", "999"], ["--instance", "999"]),
    ("port too big", lambda f: ["run", "--api-port", "70000"], ["--api-port", "70000"]),
    ("route start word", lambda f: ["plan", "route", "--start", "abc", "--goal", "1,1"],
     ["--start", "'abc'"]),
    ("route start NaN", lambda f: ["plan", "route", "--start", "nan,1", "--goal", "1,1"],
     ["--start", "finite"]),
    ("route start -150,150", lambda f: ["plan", "route", "--start", "-150", "--goal", "1,1"],
     ["--start", "'-150'"]),
    ("route scenario bad field", lambda f: ["plan", "route", "--scenario", str(f["bad_field"]),
                                            "--start", "0,0", "--goal", "1,1"],
     ["--scenario", "field.toml", "seed"]),
    ("tune vehicle binary", lambda f: ["tune", "--vehicle", str(f["junk"])],
     ["--vehicle", "junk.bin", "UTF-8"]),
    ("tune vehicle bad field", lambda f: ["tune", "--vehicle", str(f["veh_field"])],
     ["--vehicle", "veh.toml", "mass_kg"]),
    ("route plan binary", lambda f: ["plan", "route", "--mission", str(f["plan_junk"])],
     ["--mission", "j.plan", "UTF-8"]),
    ("params --write under a file", lambda f: ["params", "--write", str(f["a_file"] / "p.md")],
     ["--write", "afile/p.md"]),
    ("demo log dir is a file", lambda f: ["demo", "--log-dir", str(f["a_file"])],
     ["--log-dir", "afile", "not a directory"]),
    ("bench runs zero", lambda f: ["bench", "speed", "--runs", "0"], ["--runs", "0"]),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "expect"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_exit_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: Callable[[Files], list[str]],
    expect: list[str],
) -> None:
    words = argv(_files(tmp_path))
    try:
        rc = main(words)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for part in expect:
        assert part in lines[0], (part, lines[0])


def test_log_dir_refused_before_the_vehicle_starts(tmp_path: Path) -> None:
    """The real console entry: no traceback, nothing bound, nothing written, fast."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    out = subprocess.run(
        [sys.executable, "-m", "autopilot.sitl.cli", "run", "--log-dir", str(afile)],
        capture_output=True, text=True, timeout=60, env=env,
    )  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.splitlines() == [f"hexsitl: error: --log-dir: {afile}: exists and is "
                                       "not a directory"]  # fmt: skip
    assert "listening" not in out.stdout.lower() and afile.read_text() == "x"


def test_log_dir_without_permission(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A directory this user may not write (for root, which may write any mode, sysfs)."""
    if os.geteuid() == 0:
        target, reason = Path("/sys/hexsitl-logs"), "cannot write there: Operation not permitted"
    else:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        target, reason = locked / "logs", "cannot write there: Permission denied"
    assert main(["run", "--log-dir", str(target)]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"hexsitl: error: --log-dir: {target}: {reason}"
    ]
