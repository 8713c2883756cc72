"""Pages of the documentation site generated from the code (docs/hooks.py puts them into the pages at build
time, so nothing is written twice): the configuration reference from the blocks' schema and their base
files, the wiring table of the single leg's graph, and the benchmarks' figures from their output files
(sap_leg.tools.bench.record). No ROS import."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

from sap_leg.core.config import BLOCKS, Fault, config_dir, describe_allowed, field_kinds, kind_word, read_yaml_mapping
from sap_leg.core.config.robot import RobotFault, RobotParams, robot_dir
from sap_leg.core.wiring import DIAGNOSTICS, LEG_GRAPH

__all__ = ["benchmark_results", "config_keys", "config_reference", "results_dir", "wiring_reference"]

_COMMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):[^#]*#\s*(.*)$")


def _reasons(path: Path) -> dict[str, str]:
    """Key -> the trailing comment of its line in a base file (its unit and the reason for its value)."""
    reasons = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        match = _COMMENT.match(line)
        if match:
            reasons[match.group(1)] = match.group(2).strip()
    return reasons


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _value(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _blocks() -> list[tuple[str, type[Any], Path | None, str]]:
    """(setting prefix, block class, base file or None, what it is) of every block a scenario sets."""
    base = config_dir()
    rows: list[tuple[str, type[Any], Path | None, str]] = [
        (name, cls, base / f"{name}.yaml", (cls.__doc__ or "").strip()) for name, cls in BLOCKS.items()
    ]
    rows.append(("faults[i]", Fault, None, (Fault.__doc__ or "").strip()))
    rows.append(("robot", RobotParams, robot_dir() / "robot.yaml", (RobotParams.__doc__ or "").strip()))
    rows.append(("faults[i] (robot)", RobotFault, None, (RobotFault.__doc__ or "").strip()))
    return rows


def config_keys() -> list[tuple[str, str, str]]:
    """(prefix, key, allowed) of every key a scenario, a robot scenario or ``--set`` accepts, with the
    description of its allowed values that the validation's errors print (schema.describe_allowed)."""
    keys = []
    for prefix, cls, _, _ in _blocks():
        kinds = field_kinds(cls)
        for f in dataclasses.fields(cls):
            keys.append((prefix, f.name, describe_allowed(f.metadata, kind_word(kinds[f.name]))))
    return keys


def _tool_files() -> list[tuple[str, type[Any], Path | None, str]]:
    """(section, class, file, what it is) of the tools' own files: read by a tool, not set by a scenario."""
    from sap_leg.core.conformance import ConformTolerances

    what = (ConformTolerances.__doc__ or "").strip() + " Read by `sapleg conform`; not a scenario's key."
    return [("conform", ConformTolerances, config_dir() / "conform.yaml", what)]


def config_reference() -> str:
    """Markdown: one section a block, one row a key: unit, base value, allowed values, live or not, meaning
    and the base file's reason for the value; then the tools' own files (sapleg conform's tolerances)."""
    out = []
    for prefix, cls, path, what in [*_blocks(), *_tool_files()]:
        kinds = field_kinds(cls)
        base = read_yaml_mapping(path) if path is not None else {}
        reasons = _reasons(path) if path is not None else {}
        where = f"`{path.relative_to(path.parents[1])}`" if path is not None else "a scenario's `faults:` list"
        out += [f"### `{prefix}`", "", " ".join(what.split()), "", f"Base values: {where}.", ""]
        out += [
            "| key | unit | base value | allowed | live | meaning | why this value |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for f in dataclasses.fields(cls):
            meta = f.metadata
            if not meta.get("doc") or not meta.get("unit"):
                raise ValueError(f"config reference: {prefix}.{f.name} has no meaning or no unit in its spec()")
            value = _value(base[f.name]) if f.name in base else "(required)" if path is None else ""
            out.append(
                "| "
                + " | ".join(
                    _cell(c)
                    for c in (
                        f"`{f.name}`",
                        meta["unit"],
                        value,
                        describe_allowed(meta, kind_word(kinds[f.name])),
                        "yes" if meta["live"] else "",
                        meta["doc"],
                        reasons.get(f.name, ""),
                    )
                )
                + " |"
            )
        out.append("")
    return "\n".join(out)


def wiring_reference() -> str:
    """Markdown: the single leg's topics (sap_leg.core.wiring), in the order a tick produces them."""
    out = [
        "| topic | type | publisher | subscribers (nodes) | every | QoS | watchdog |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for t in (*LEG_GRAPH.topics, DIAGNOSTICS):
        name = t.name if t.name.startswith("/") else f"{LEG_GRAPH.namespace}/{t.name}"
        out.append(
            "| "
            + " | ".join(
                _cell(c)
                for c in (
                    f"`{name}`",
                    f"`{t.type_name}`",
                    t.publisher,
                    ", ".join(t.subscribers) or "(tools only)",
                    t.every + (" (lockstep only)" if t.lockstep_only else ""),
                    t.qos,
                    t.watchdog or "",
                )
            )
            + " |"
        )
    return "\n".join(out) + "\n"


def results_dir() -> Path:
    """``docs/bench-results/``: the benchmarks' output files of record, one ``NAME.json`` a benchmark."""
    from sap_leg.resources import checkout_root

    return checkout_root() / "docs" / "bench-results"


def benchmark_results(directory: Path | None = None) -> str:
    """Markdown: a section per output file of ``directory`` (default :func:`results_dir`), in the order
    ``sapleg bench`` lists the benchmarks: the command, when, at which revision, the machine's phase, the
    exit code and wall time, then what it printed.

    Raises:
        ValueError: a file that is not a benchmark's output (sap_leg.tools.bench.record.read_result), or one
            named for no benchmark.
    """
    from sap_leg.tools.bench.record import read_result
    from sap_leg.tools.cli import BENCHMARKS

    where = directory or results_dir()
    files = {p.stem: p for p in sorted(where.glob("*.json"))}
    unknown = sorted(set(files) - set(BENCHMARKS))
    if unknown:
        raise ValueError(f"docs: {where}: {', '.join(unknown)}.json: no such benchmark ({', '.join(BENCHMARKS)})")
    out = []
    for name in (b for b in BENCHMARKS if b in files):
        r = read_result(files[name])
        ph = r["phase"]
        out += [
            f"### {name}",
            "",
            f"`{r['command']}`: {r['started_utc'].replace('T', ' ').replace('+00:00', ' UTC')}, revision "
            f"`{r['revision']}`, {r['wall_s']:g} s, exit {r['exit_code']}. The machine's phase: a 10M-iteration "
            f"Python loop in {ph['python_loop_10M_s']:g} s, load {ph['load_1min']:g} on {ph['cores']} cores.",
            "",
            "```text",
            *r["output"],
            "```",
            "",
        ]
    missing = [b for b in BENCHMARKS if b not in files]
    if missing:
        out.append("Not recorded here yet (run it with `--save docs/bench-results`): " + ", ".join(missing) + ".")
    return "\n".join(out) + "\n"
