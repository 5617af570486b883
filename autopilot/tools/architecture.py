"""The package picture of docs/architecture.md, drawn from the code's own imports.

``python -m autopilot.tools.architecture --write docs/architecture.md`` rewrites the block
between the two markers of that page: a Mermaid graph of which package imports which (every
``import`` statement counts, also those inside functions) and a table of the messages in
``autopilot.msg`` with the packages that use each. A unit test checks the page is current,
so the picture cannot drift from the code.
"""

from __future__ import annotations

import argparse
import ast
from collections import defaultdict
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TOP_PACKAGES = ("autopilot", "sim", "gcs_scripts")
BEGIN = (
    "<!-- BEGIN GENERATED: python -m autopilot.tools.architecture --write docs/architecture.md -->"
)
END = "<!-- END GENERATED -->"
FLIGHT_STACK = (
    "msg", "lib", "params", "estimation", "control", "commander", "navigation", "payload",
    "mavlink",
)  # fmt: skip


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


@cache
def _imports(path: Path) -> frozenset[str]:
    """Every module named by an import statement in ``path`` (absolute imports only);
    parsed once per file (the graph and the message table both read every file)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return frozenset(out)


def package_of(module: str) -> str | None:
    """The node a module belongs to: ``autopilot.<sub>``, ``sim`` or ``gcs_scripts``."""
    parts = module.split(".")
    if parts[0] not in TOP_PACKAGES:
        return None
    if parts[0] == "autopilot":
        return f"autopilot.{parts[1]}" if len(parts) > 1 and not parts[1].startswith("_") else None
    return parts[0]


def source_files() -> list[Path]:
    return sorted(p for top in TOP_PACKAGES for p in (ROOT / top).rglob("*.py"))


def package_graph() -> dict[str, set[str]]:
    """Package -> the packages it imports (self-imports left out)."""
    graph: dict[str, set[str]] = defaultdict(set)
    for path in source_files():
        src = package_of(_module_name(path))
        if src is None:
            continue
        graph.setdefault(src, set())
        for mod in _imports(path):
            dst = package_of(mod)
            if dst is not None and dst != src:
                graph[src].add(dst)
    return dict(graph)


def message_users() -> dict[str, set[str]]:
    """``autopilot.msg.<module>`` -> the packages that import it."""
    users: dict[str, set[str]] = defaultdict(set)
    for path in source_files():
        src = package_of(_module_name(path))
        if src is None or src == "autopilot.msg":
            continue
        for mod in _imports(path):
            parts = mod.split(".")
            is_msg = parts[:2] == ["autopilot", "msg"] and len(parts) >= 3
            if is_msg and (ROOT / "autopilot" / "msg" / f"{parts[2]}.py").exists():
                users[parts[2]].add(src)
    return dict(users)


def _node(pkg: str) -> str:
    return pkg.replace(".", "_")


def _label(pkg: str) -> str:
    return pkg.removeprefix("autopilot.")


def generated_block() -> str:
    graph = package_graph()
    lines = [BEGIN, "", "```mermaid", "flowchart LR"]
    groups = {
        "flight stack": [p for p in graph if _label(p) in FLIGHT_STACK],
        "composition root and tools": [p for p in graph if _label(p) in ("sitl", "tools")],
        "world": [p for p in graph if p == "sim"],
        "clients": [p for p in graph if p == "gcs_scripts"],
    }
    for title, members in groups.items():
        lines.append(f'  subgraph {title.replace(" ", "_")}["{title}"]')
        lines += [f'    {_node(p)}["{_label(p)}"]' for p in sorted(members)]
        lines.append("  end")
    for src in sorted(graph):
        lines += [f"  {_node(src)} --> {_node(dst)}" for dst in sorted(graph[src])]
    lines += ["```", "", "| message module (`autopilot.msg`) | used by |", "|---|---|"]
    for msg, users in sorted(message_users().items()):
        lines.append(f"| `{msg}` | {', '.join(sorted(_label(u) for u in users))} |")
    lines += ["", END]
    return "\n".join(lines)


def render(page: str) -> str:
    """``page`` with its generated block replaced by the current one."""
    head, sep, rest = page.partition(BEGIN)
    if not sep:
        raise ValueError(f"no '{BEGIN}' marker in the page")
    _, sep2, tail = rest.partition(END)
    if not sep2:
        raise ValueError(f"no '{END}' marker after the begin marker")
    return head + generated_block() + tail


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, help="rewrite the generated block of this page")
    args = ap.parse_args(argv)
    if args.write is None:
        print(generated_block())
        return 0
    args.write.write_text(render(args.write.read_text()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
