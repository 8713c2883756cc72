"""MkDocs hook: the generated parts of the pages (sap_leg.tools.docs), put in at build time so that nothing
is written twice. A page asks for one with a line holding only its marker, e.g. ``<!-- generated: config -->``."""

from __future__ import annotations

from typing import Any

from sap_leg.tools.docs import benchmark_results, config_reference, wiring_reference

_GENERATED = {"config": config_reference, "wiring": wiring_reference, "benchmarks": benchmark_results}


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    out = []
    for line in markdown.split("\n"):
        text = line.strip()
        if text.startswith("<!-- generated:") and text.endswith("-->"):
            name = text.removeprefix("<!-- generated:").removesuffix("-->").strip()
            if name not in _GENERATED:
                raise ValueError(f"docs: unknown generated part {name!r}; known: {', '.join(_GENERATED)}")
            out.append(_GENERATED[name]())
        else:
            out.append(line)
    return "\n".join(out)
