"""Markdown pieces of the generated reports: tables, numbers, replacing one section."""
from __future__ import annotations

import math
from typing import Any, Sequence


def md_table(headings: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table (``|`` in cells escaped)."""
    def cell(value: Any) -> str:
        return str(value).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(cell(h) for h in headings) + " |",
             "| " + " | ".join("---" for _ in headings) + " |"]
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def replace_section(report_text: str, head: str, section: str) -> str:
    """``report_text`` with the section starting at ``head`` (up to the next heading of the
    same or a higher level) replaced by ``section``, or ``section`` appended."""
    level = len(head) - len(head.lstrip("#"))
    lines = report_text.splitlines(keepends=True)
    start = next((i for i, ln in enumerate(lines) if ln.rstrip("\n") == head), None)
    if start is None:
        return report_text.rstrip("\n") + "\n\n" + section.rstrip("\n") + "\n"
    end = next((j for j in range(start + 1, len(lines))
                if lines[j].startswith("#") and len(lines[j]) - len(lines[j].lstrip("#")) <= level), len(lines))
    return "".join(lines[:start]) + section.rstrip("\n") + "\n\n" + "".join(lines[end:])


def fmt_num(value: Any, spec: str, unit: str = "") -> str:
    """``value`` formatted with ``spec`` and ``unit``; "-" for a missing or non-finite one."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return "-"
    return f"{value:{spec}}{unit}"
