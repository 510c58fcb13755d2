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


KEPT_HEAD = "## Kept from the previous REPORT.md (written by hand, not regenerated)"


def _blocks(text: str, level: int) -> list[tuple[str, str]]:
    """(heading line, block up to the next heading of ``level`` or higher) per heading of ``level``."""
    lines = text.splitlines(keepends=True)
    marks = "#" * level + " "
    out = []
    for i, ln in enumerate(lines):
        if ln.startswith(marks):
            j = next((k for k in range(i + 1, len(lines))
                      if lines[k].startswith("#") and len(lines[k]) - len(lines[k].lstrip("#")) <= level), len(lines))
            out.append((ln.rstrip("\n"), "".join(lines[i:j])))
    return out


def keep_hand_written(old_text: str, new_text: str) -> str:
    """``new_text`` plus every ``##``/``###`` section of ``old_text`` whose heading it lacks
    (sections written by hand or by another command, which a regenerated report would
    otherwise drop), appended under :data:`KEPT_HEAD` in their old order."""
    have = {ln.rstrip("\n") for ln in new_text.splitlines() if ln.startswith("#")}
    kept: list[str] = []
    taken: set[str] = set()
    old_body = old_text.split(KEPT_HEAD, 1)
    old_text = old_body[0] + (old_body[1] if len(old_body) > 1 else "")
    for head, block in _blocks(old_text, 2):
        if head not in have and head != KEPT_HEAD:
            kept.append(block)
            taken.update(ln.rstrip("\n") for ln in block.splitlines() if ln.startswith("#"))
    for head, block in _blocks(old_text, 3):
        if head not in have and head not in taken:
            kept.append(block)
            taken.add(head)
    if not kept:
        return new_text
    return (new_text.rstrip("\n") + "\n\n" + KEPT_HEAD + "\n\n"
            + "\n".join(b.rstrip("\n") + "\n" for b in kept))
