"""GitHub-flavoured Markdown tables, as the tools write them (`cosim compare`'s table, the conformance tables).

A cell holds any text: a ``|`` would end the cell and a line break the row, so both are escaped
(``\\|``; ``<br>``, which GFM renders inside a cell). Tested with a Markdown parser (markdown-it-py).
"""

from __future__ import annotations

from typing import Iterable, Sequence


def cell(text: object) -> str:
    """One cell's text with ``\\`` and ``|`` escaped and line breaks as ``<br>``."""
    s = str(text).replace("\\", "\\\\").replace("|", "\\|")
    return "<br>".join(s.splitlines()).strip()


def table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> str:
    """The table (header, delimiter row, one line per row), ending in a newline."""
    lines = ["| " + " | ".join(map(cell, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(cell, r)) + " |" for r in rows]
    return "\n".join(lines) + "\n"
