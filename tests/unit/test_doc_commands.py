"""Every shell command shown in README.md and docs/user_guide.md runs (issue 10).

Commands come from the ```sh blocks (one per line, ``\\`` continuations joined, ``&&``
chains split, ``# comments`` dropped) and from inline ```hexsitl ...``` spans in the
prose. Each distinct command runs once, from a scratch directory in which ``sim`` links to
this checkout's (relative paths resolve as in a checkout), ``hexsitl`` and ``python`` being
this checkout's CLI and interpreter. ``plan`` commands run first (they write the plans
the others read), the rest in document order. Every ``hexsitl run`` gets free local and
remote ports instead of PX4 SITL's fixed ones, so that neither a port held by another
process fails it nor a client listening on 14540/14550 (another test, a user's script)
receives its telemetry. Commands that cannot run in CI or
would not end by themselves run in the short variant listed in ``SUBSTITUTIONS`` with its
reason; an entry whose command left the docs fails the test, so the list stays honest.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.integration.vehicle_process import free_udp_port

REPO = Path(__file__).resolve().parents[2]
DOCS = ("README.md", "docs/user_guide.md")
CLI = [sys.executable, "-m", "autopilot.sitl.cli"]
PROGRAMS = {
    "hexsitl": CLI,
    "python": [sys.executable],
    "python3": [sys.executable],
    ".venv/bin/python": [sys.executable],
}
COMMAND_TIMEOUT_S = 120.0
SKIP = None

# exact command as extracted -> (what runs instead, or SKIP; why)
SUBSTITUTIONS: dict[str, tuple[list[str] | None, str]] = {
    "python3 -m venv .venv": (SKIP, "creates the environment CI already runs in"),
    ".venv/bin/pip install -e .[test]": (SKIP, "needs the network; CI installed it so"),
    ".venv/bin/python -m pytest": (SKIP, "the whole suite, of which this test is part"),
    "hexsitl run": (
        ["hexsitl", "run", "--exit-after", "1"],
        "real time and no end: one sim second proves it starts and stops cleanly",
    ),
    "hexsitl run --speedup 10": (
        ["hexsitl", "run", "--speedup", "10", "--exit-after", "5"],
        "no end without a client: five sim seconds",
    ),
    "hexsitl run --instance 1": (
        ["hexsitl", "run", "--instance", "1", "--exit-after", "1"],
        "real time and no end: one sim second",
    ),
    "hexsitl run --scenario my_area.toml": (
        ["hexsitl", "run", "--scenario", "sim/scenarios/fire_survey.toml", "--exit-after", "1"],
        "my_area.toml stands for the user's own file: a shipped scenario instead",
    ),
    "hexsitl run --scenario urban": (
        ["hexsitl", "run", "--scenario", "urban", "--exit-after", "1"],
        "real time and no end: one sim second proves the name loads and the vehicle starts",
    ),
    "hexsitl run --vehicles 3 --scenario fire_survey --speedup 5 --log-dir fleet": (
        [
            "hexsitl",
            "run",
            "--vehicles",
            "3",
            "--scenario",
            "fire_survey",
            "--speedup",
            "5",
            "--log-dir",
            "fleet",
            "--exit-after",
            "2",
        ],
        "no end without a client: two sim seconds of the three vehicles",
    ),
    "hexsitl bench fleet": (
        ["hexsitl", "bench", "fleet", "--help"],
        "named in prose (minutes of fleet runs and survey flights): --help proves it parses",
    ),
    "hexsitl report fleet/vehicle2": (
        ["hexsitl", "report", "--help"],
        "named in prose; `hexsitl report logs` above draws a whole report already",
    ),
    "hexsitl run --scenario fire_survey": (
        ["hexsitl", "run", "--scenario", "fire_survey", "--exit-after", "1"],
        "real time and no end: one sim second",
    ),
    "hexsitl run --scenario FILE": (
        ["hexsitl", "run", "--scenario", "sim/scenarios/fire_survey.toml", "--exit-after", "1"],
        "FILE is a placeholder: a shipped scenario instead",
    ),
    "hexsitl demo": (
        ["hexsitl", "demo", "--speedup", "20"],
        "the same survey, script and report at twice the default speed-up (~65 -> ~35 s)",
    ),
    "hexsitl bench speed": (
        ["hexsitl", "bench", "speed", "--runs", "1", "--no-client"],
        "three runs with and without a client take over a minute: one headless run",
    ),
    "hexsitl bench thesis": (
        ["hexsitl", "bench", "thesis", "--cases", "4.1", "--duration-s", "10"],
        "five cases at full length take minutes: the first case, 10 s",
    ),
    "hexsitl bench soak --sim-s 3600": (
        ["hexsitl", "bench", "soak", "--sim-s", "120"],
        "the full sim-hour takes minutes at --speedup max: two sim-minutes prove it runs",
    ),
    "hexsitl bench fire": (
        ["hexsitl", "bench", "fire", "--help"],
        "named in prose (several minutes of survey flights): --help proves it parses",
    ),
    "hexsitl report": (
        ["hexsitl", "report", "--help"],
        "named in prose; `hexsitl report logs` above draws a whole report already",
    ),
    "hexsitl report LOG_DIR": (
        ["hexsitl", "report", "logs", "--animation", "none"],
        "LOG_DIR is a placeholder: the logs of the run above (animation already drawn once)",
    ),
    "hexsitl plan survey": (["hexsitl", "plan", "survey", "--help"], "named in prose: --help"),
    "hexsitl plan survey --pattern lawnmower --json --out ...": (
        [
            "hexsitl",
            "plan",
            "survey",
            "--pattern",
            "lawnmower",
            "--json",
            "--out",
            "survey_json.plan",
            "--polygon",
            "100,-400;100,-200;300,-200;300,-400",
        ],
        "'...' stands for the rest of a survey command line: the README's polygon",
    ),
}


def _blocks(text: str) -> list[str]:
    return [m.group(1) for m in re.finditer(r"^```(?:sh|bash|shell)\n(.*?)^```", text, re.M | re.S)]


def doc_commands() -> list[tuple[str, list[str]]]:
    """(where, tokens) of every command shown, in document order, duplicates dropped."""
    seen: set[str] = set()
    out: list[tuple[str, list[str]]] = []

    def add(where: str, tokens: list[str]) -> None:
        if tokens[:1] == [".venv/bin/hexsitl"]:  # the venv's entry point is `hexsitl`
            tokens = ["hexsitl", *tokens[1:]]
        key = " ".join(tokens)
        if tokens and key not in seen:
            seen.add(key)
            out.append((where, tokens))

    for doc in DOCS:
        text = (REPO / doc).read_text()
        for block in _blocks(text):
            for line in block.replace("\\\n", " ").splitlines():
                tokens = shlex.split(line, comments=True)
                chain: list[str] = []
                for tok in [*tokens, "&&"]:
                    if tok == "&&":
                        add(doc, chain)
                        chain = []
                    else:
                        chain.append(tok)
        for m in re.finditer(r"(?<!`)`(hexsitl [^`]+)`(?!`)", text):
            add(doc, shlex.split(" ".join(m.group(1).split())))
    return out


def _argv(tokens: list[str]) -> list[str]:
    program = PROGRAMS.get(tokens[0])
    assert program is not None, f"no runner for {tokens[0]!r}: add it to PROGRAMS"
    argv = program + tokens[1:]
    if program is CLI and tokens[1:2] == ["run"] and "--help" not in tokens:
        argv += ["--api-local-port", "0", "--gcs-local-port", "0"]
        argv += ["--api-port", str(free_udp_port()), "--gcs-port", str(free_udp_port())]
    return argv


def test_the_extraction_finds_the_documented_commands() -> None:
    keys = [" ".join(t) for _, t in doc_commands()]
    assert "hexsitl plan route --start -150,150 --goal 250,150 --out routed.plan " \
        "--image route.png" in keys  # fmt: skip
    assert any(k.startswith("hexsitl plan survey --pattern lawnmower --polygon") for k in keys)
    assert "hexsitl report logs" in keys and "hexsitl demo" in keys
    stale = sorted(set(SUBSTITUTIONS) - set(keys))
    assert not stale, f"substitutions for commands no longer in the docs: {stale}"
    for key, (_, why) in SUBSTITUTIONS.items():
        assert why, key


@pytest.mark.timeout(600)
def test_every_documented_command_runs(tmp_path: Path) -> None:
    (tmp_path / "sim").symlink_to(REPO / "sim")
    env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND="Agg")
    commands = doc_commands()
    commands.sort(key=lambda c: c[1][:2] != ["hexsitl", "plan"])  # stable: plans first
    timings: list[str] = []
    for where, tokens in commands:
        key = " ".join(tokens)
        replacement, _ = SUBSTITUTIONS.get(key, (tokens, ""))
        if replacement is SKIP:
            continue
        argv = _argv(replacement)
        t0 = time.monotonic()
        proc = subprocess.run(
            argv, cwd=tmp_path, env=env, capture_output=True, text=True,
            timeout=COMMAND_TIMEOUT_S, stdin=subprocess.DEVNULL,
        )  # fmt: skip
        timings.append(f"{time.monotonic() - t0:6.1f} s  {key}")
        assert proc.returncode == 0, (
            f"{where}: `{key}` (ran {shlex.join(argv)}) exited {proc.returncode}:\n"
            f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
        )
    print("\n".join(timings))
