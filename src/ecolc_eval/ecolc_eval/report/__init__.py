"""The results documents, figures and ``results/REPORT.md``.

* :mod:`ecolc_eval.report.results` — a study's results document (``results/<name>.json``);
* :mod:`ecolc_eval.report.trajectory` — the CAV's track and cut-in predictions from a bag;
* :mod:`ecolc_eval.report.figures` — PNG figures of the experiments;
* :mod:`ecolc_eval.report.plot_run` — the time-space diagram of one recorded run (a tool that
  only reads a bag: ``python -m ecolc_eval.report.plot_run``);
* :mod:`ecolc_eval.report.paper_values` — the paper's published numbers;
* :mod:`ecolc_eval.report.finding` — REPORT.md's first paragraph;
* :mod:`ecolc_eval.report.discussion` — REPORT.md's "where ours differ" section;
* :mod:`ecolc_eval.report.oracle_report` — REPORT.md's section on the oracle ceiling;
* :mod:`ecolc_eval.report.markdown` — Markdown pieces: tables, numbers, replacing a section;
* :mod:`ecolc_eval.report.report_md` — ``results/REPORT.md`` itself.
"""
