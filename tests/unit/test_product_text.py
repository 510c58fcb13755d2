"""The product's text speaks to a reader of the repository.

A reader has the code, the docs and the results, not the tracker nor the history of the
work: the docs, README, REPORT.md and the package sources name a study or a behaviour,
never an issue number, and read as a description, never as a work diary ("this morning",
"today", "the previous session") nor as the work's bookkeeping (the branch or the developer
a change came from, a rebase).
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: An issue number of this project: "issue 9", "issue-9", "issues 3 and 6", "#13". A reference into
#: another project's tracker (``ros2/rclpy#1547``) is a citation a reader can follow, and a
#: quoted "#..." in code is a string (a colour, an anchor), not prose.
ISSUE = re.compile(r"\bissues?[ -]?#?\d+|(?<![\w/#&'\"])#\d+\b", re.IGNORECASE)

#: Words of a diary: when the text was written, relative to work nobody can see. A SUMO or
#: libsumo "session" is a thing of the product ("this session" in the bridge is the libsumo
#: one), and the oracle's series have a first and a last pass, so neither word is one alone.
DIARY = re.compile(r"\b(?:today|tonight|yesterday|this (?:morning|afternoon|evening|week)"
                   r"|(?:previous|last|next|earlier|later) session"
                   r"|(?:third|fourth|fifth|sixth|seventh|eighth|ninth|tenth) pass)\b", re.IGNORECASE)

#: Words of the work's bookkeeping: the git branch a change was made on, the developer who
#: made it, a rebase. A branch of an algorithm ("the right branch" of SUMO's lane changer)
#: or git's "main" as a commit reference is a thing a reader can look up, so neither matches.
WORKFLOW = re.compile(r"\b(?:(?:this|our|my) |(?:on|of) (?:the )?)branch\b|\b(?:branch|helper) h\d+\b"
                      r"|/tmp/h\d+_|\b(?:after )?the rebase\b", re.IGNORECASE)


#: (file, word) pairs whose text is rewritten with a change under way elsewhere; each goes
#: when that change lands. Any other occurrence in these files still fails.
PENDING: set = set()


def product_files() -> list[Path]:
    files = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md", ROOT / "results" / "REPORT.md"]
    files += sorted((ROOT / "src").glob("*/**/*.py"))
    return [p for p in files if p.is_file()]


def offending_lines(text: str) -> list[tuple[int, str]]:
    found = []
    for lineno, line in enumerate(text.splitlines(), 1):
        for m in list(ISSUE.finditer(line)) + list(DIARY.finditer(line)) + list(WORKFLOW.finditer(line)):
            found.append((lineno, m.group(0)))
    return found


@pytest.mark.parametrize("line, expected", [
    ("see issue 9 for the study", ["issue 9"]),
    ("the direct path (#13's)", ["#13"]),
    ("Issues 3 and 6", ["Issues 3"]),
    ("measured this morning on the full run", ["this morning"]),
    ("as the previous session found", ["previous session"]),
    ("the ninth digit changed today", ["today"]),
    ("fixed upstream by ros2/rclpy#1547", []),
    ("see #7 and #12", ["#7", "#12"]),
    ("x = d['#1']  # 1 m ahead; colour '#123456'", []),
    ("the fifth pass cut the wall time", ["fifth pass"]),
    ("apply_accel needs cav_mode 'external' (this session was started with", []),
    ("a second pass for the metadata; every seed's last pass", []),
    ("libsumo allows one session per process", []),
    ("closed loop in the issue-9 section below", ["issue-9"]),
    ("code of branch h10 = main f1d05ef", ["of branch"]),
    ("the helper h10 measured it", ["helper h10"]),
    ("ran on main f1d05ef (+ this branch)", ["this branch"]),
    ("seeds 12-20 after the rebase onto main bbdae66", ["after the rebase"]),
    ("--results /tmp/h10_eo --no-accuracy", ["/tmp/h10_"]),
    ("up to the right branch accruing negative gains", []),
    ("the runs of commit 1723519 on main", []),
])
def test_the_patterns_find_issue_numbers_and_diary_words_and_nothing_else(line, expected):
    assert [word for _, word in offending_lines(line)] == expected


def test_no_issue_number_or_diary_word_in_the_product():
    offenders = []
    for path in product_files():
        rel = path.relative_to(ROOT).as_posix()
        for lineno, word in offending_lines(path.read_text(encoding="utf-8")):
            if (rel, word) in PENDING:
                continue
            offenders.append(f"{path.relative_to(ROOT)}:{lineno}: {word!r}")
    assert len(product_files()) > 100
    assert not offenders, ("name the study or the behaviour instead of an issue number, and describe "
                           "instead of telling when:\n" + "\n".join(offenders))
