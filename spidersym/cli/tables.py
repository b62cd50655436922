"""Formatting of tables for the CLI: text, CSV, Markdown, LaTeX and JSON."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from enum import Enum
from typing import Any

__all__ = ["TableFormat", "format_table"]


class TableFormat(Enum):
    """Output formats of the CLI's tables."""

    TEXT = "text"
    CSV = "csv"
    MARKDOWN = "markdown"
    LATEX = "latex"
    JSON = "json"


def format_table(
    header: Sequence[str],
    rows: Sequence[Sequence[Any]],
    fmt: TableFormat,
    *,
    title: str = "",
    json_payload: Any = None,
) -> str:
    """Render ``rows`` under ``header``. JSON renders ``json_payload`` when given, else a list of
    objects keyed by the header.
    """
    cells = [[str(c) for c in row] for row in rows]
    if fmt is TableFormat.CSV:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(cells)
        return buf.getvalue()
    if fmt is TableFormat.JSON:
        payload = json_payload if json_payload is not None else [dict(zip(header, row)) for row in rows]
        return json.dumps(payload, indent=2) + "\n"
    if fmt is TableFormat.MARKDOWN:
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(row) + " |" for row in cells]
        return "\n".join(lines) + "\n"
    if fmt is TableFormat.LATEX:
        lines = [r"\begin{tabular}{" + "r" * len(header) + "}", r"\hline"]
        lines.append(" & ".join(header) + r" \\")
        lines.append(r"\hline")
        lines += [" & ".join(row) + r" \\" for row in cells]
        lines += [r"\hline", r"\end{tabular}"]
        return "\n".join(lines) + "\n"
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(header)]
    out = [title] if title else []
    out.append("  ".join(h.rjust(w) for h, w in zip(header, widths)))
    out.append("  ".join("-" * w for w in widths))
    out += ["  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in cells]
    return "\n".join(out) + "\n"
