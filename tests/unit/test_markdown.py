"""ecolc_eval.report.markdown: the report's tables, numbers and section replacement."""
from __future__ import annotations

import math

from ecolc_eval.report.markdown import fmt_num, md_table, replace_section


def test_md_table_escapes_pipes_and_newlines():
    text = md_table(["a", "b"], [["x|y", "1\n2"]])
    assert text.splitlines() == ["| a | b |", "| --- | --- |", "| x\\|y | 1 2 |"]


def test_fmt_num_dashes_what_is_not_a_finite_number():
    assert fmt_num(-1.234, "+.2f", " %") == "-1.23 %"
    assert [fmt_num(v, ".2f") for v in (None, math.nan, math.inf, True, "3")] == ["-"] * 5


def test_replace_section_replaces_up_to_the_next_heading_of_its_level_or_appends():
    text = "# R\n\n## A\nold\n### A.1\nold too\n## B\nkeep\n"
    out = replace_section(text, "## A", "## A\nnew")
    assert out == "# R\n\n## A\nnew\n\n## B\nkeep\n"
    assert replace_section("# R\n", "## C", "## C\nc") == "# R\n\n## C\nc\n"


def test_a_regenerated_report_keeps_the_sections_it_does_not_write():
    from ecolc_eval.report.markdown import KEPT_HEAD, keep_hand_written

    old = ("# R\n\n## Experiments\nold numbers\n### (i) x\nold\n## Controller (by hand)\ntext\n"
           "### Pareto\nmore\n## Figures\n### LC\ngen\n### Shipped together (by hand)\nmine\n")
    new = "# R\n\n## Experiments\nnew numbers\n### (i) x\nnew\n## Figures\n### LC\ngen2\n"
    out = keep_hand_written(old, new)
    assert out.startswith(new.rstrip("\n"))
    kept = out.split(KEPT_HEAD)[1]
    assert "## Controller (by hand)\ntext\n### Pareto\nmore" in kept
    assert "### Shipped together (by hand)\nmine" in kept
    assert "old numbers" not in out and "gen\n" not in kept
    # a second regeneration keeps them once, not twice
    again = keep_hand_written(out, new)
    assert again.count("## Controller (by hand)") == 1 and again.count(KEPT_HEAD) == 1
    assert keep_hand_written(new, new) == new
