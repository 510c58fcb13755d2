"""The registry's command studies (ecolc_eval.studies.command_studies): their command lines,
that every one of them is a call its command accepts, how ``reproduce`` selects and runs
them (the child process faked), and one real run of the cheap safety study, whose numbers
must equal the committed results file."""
from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from ecolc_eval import reproduce as reproduce_module
from ecolc_eval.studies import command_studies
from ecolc_eval.studies.command_studies import COMMAND_KINDS, CommandKind, command_arguments, command_line
from ecolc_eval.studies.experiments import registry, study_from_spec

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "results"

#: Files of results/ that no study of the registry writes, and why.
NOT_FROM_THE_REGISTRY = {
    "bench.json": "the benchmarks' numbers (make bench), not a study",
    "soak.json": "the soak test of the node graph (bench/), not a study",
    "reproduce_run.json": "the run facts reproduce itself writes",
    "arithmetic_change.json": "runs of two versions of the code (reference_change), not one checkout's",
}


def outputs(e) -> set[str]:
    """The files of results/ a study writes (JSON documents only)."""
    if e.runs_a_command:
        return {e.output}
    if e.reported:
        return {f"{e.name}.json"} | ({f"{e.name}_runs.json"} if e.runs_file else set())
    if e.kind == "runs":
        return {f"{e.name}_runs.json"}
    if e.kind in ("pareto", "tuning"):
        return {f"{e.name}_runs.json", f"{e.name}.json"}
    if e.kind == "pre_declared" and e.name.startswith("worlds_"):   # its command's two files
        from ecolc_eval.studies import world_study as ws
        world, setting = e.name[len("worlds_"):].rsplit("_", 1)
        return {ws.runs_path(Path("."), world, setting).as_posix(),
                ws.oracle_path(Path("."), world, setting).as_posix()}
    return set()


def test_every_results_document_comes_from_a_study_of_the_registry():
    written = {name for e in registry() for name in outputs(e)}
    present = {p.relative_to(RESULTS).as_posix() for p in RESULTS.rglob("*.json") if "cache" not in p.parts}
    assert present - written == set(NOT_FROM_THE_REGISTRY)
    # and every command study writes a file that is committed
    assert {e.output for e in registry() if e.runs_a_command} <= present


class Parsed(Exception):
    """Raised in place of running a command once its arguments are parsed."""


@pytest.mark.parametrize("name", sorted(e.name for e in registry() if e.runs_a_command))
def test_every_command_study_is_a_call_its_command_accepts(name, monkeypatch, tmp_path):
    (e,) = [e for e in registry() if e.name == name]
    argv = command_line(e, tmp_path / "results", quick=False, workers=2)
    assert argv[:3] == [sys.executable, "-m", COMMAND_KINDS[e.kind].module]
    parse = argparse.ArgumentParser.parse_args

    def parse_then_stop(self, args=None, namespace=None):
        namespace = parse(self, args, namespace)
        raise Parsed(namespace)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_then_stop)
    monkeypatch.setenv("ECOLC_DEBUG", "1")          # entry_point: let the exception through
    module = importlib.import_module(COMMAND_KINDS[e.kind].module)
    with pytest.raises(Parsed) as parsed:
        module.main(argv[3:])
    values = vars(parsed.value.args[0])
    out_key = COMMAND_KINDS[e.kind].output_flag.lstrip("-").replace("-", "_")
    assert values[out_key] == str(tmp_path / "results" / e.output)


def test_arguments_become_options_flags_and_positionals():
    kind = CommandKind("m", positional=("runs",))
    args = {"runs": "{results}/a_runs.json", "seeds": [1, 2, 3], "oracle_mode": "cut_ins",
            "grid": True, "spread": False, "passes": 2}
    assert command_arguments(args, kind, Path("/r")) == [
        "/r/a_runs.json", "--seeds", "1", "2", "3", "--oracle-mode", "cut_ins", "--grid", "--passes", "2"]


def _study(name, **block):
    return study_from_spec(name, block)


def test_command_line_adds_output_workers_quick_and_report(tmp_path):
    accuracy = _study("accuracy", kind="accuracy")
    argv = command_line(accuracy, tmp_path, quick=True, workers=3)
    assert argv[1:] == ["-m", "ecolc_eval.studies.accuracy", "--out", str(tmp_path / "accuracy.json"),
                        "--jobs", "3", "--quick"]
    oracle = _study("o", kind="oracle", output="sub/o.json", arguments={"workers": 1, "seeds": [601]})
    argv = command_line(oracle, tmp_path, quick=True, workers=3)
    assert argv[3:] == ["--workers", "1", "--seeds", "601", "--out", str(tmp_path / "sub/o.json"),
                        "--report", str(tmp_path / "REPORT.md")]       # its workers; no --quick of its own
    quiet = _study("q", kind="oracle", report_section=False)
    assert command_line(quiet, tmp_path, quick=False, workers=2)[-2:] == ["--report", ""]


def test_a_malformed_command_study_is_a_registry_error():
    from ecolc_eval.studies.experiments import RegistryError

    with pytest.raises(RegistryError, match="arguments"):
        _study("a", kind="oracle", arguments={"seeds": {"from": 1}})
    with pytest.raises(RegistryError, match="under results"):
        _study("a", kind="oracle", output="../elsewhere.json")
    with pytest.raises(RegistryError, match="command kinds"):
        _study("a", kind="sweep", arguments={"seeds": [1]})


REGISTRY = {
    "tiny_grid": "controllers: [krauss]\nseeds: 1\nstudy: {kind: pair}\n",
    "acc": "study: {kind: accuracy, order: 110}\n",
    "safe": "study: {kind: safety, order: 111, arguments: {runs: '{results}/x_runs.json'}}\n",
    "orc": "study: {kind: oracle, order: 140, output: sub/orc.json, arguments: {passes: 1}}\n",
    "world": "controllers: [krauss]\nseeds: 1\nstudy: {kind: pre_declared, command: by hand}\n",
}


@pytest.fixture
def grids(tmp_path):
    d = tmp_path / "experiments"
    d.mkdir()
    for name, text in REGISTRY.items():
        (d / f"{name}.yaml").write_text(text)
    return d


def test_selection_make_reproduce_runs_the_cheap_command_studies_and_all_adds_the_long_ones(grids):
    names = lambda studies: [e.name for e in studies]          # noqa: E731
    assert names(reproduce_module.select([], grids)) == ["tiny_grid", "acc", "safe"]
    assert names(reproduce_module.select([], grids, quick=True)) == ["tiny_grid", "acc"]
    assert names(reproduce_module.select([], grids, everything=True)) == ["tiny_grid", "acc", "safe", "orc"]
    assert names(reproduce_module.select(["orc"], grids)) == ["orc"]
    with pytest.raises(ValueError, match="not run by this command: world"):
        reproduce_module.select(["world"], grids)
    listing = reproduce_module.registry_text(grids)
    assert "--only orc -> results/sub/orc.json" in listing and "by hand" in listing


def test_only_a_command_study_runs_its_command_and_keeps_the_earlier_run_facts(grids, tmp_path, monkeypatch):
    results, cache = tmp_path / "results", tmp_path / "cache"
    results.mkdir()
    (results / "reproduce_run.json").write_text(json.dumps({"command": "earlier", "n_configs": 7}))
    calls = []

    def fake_run(argv, **kwargs):
        calls.append(argv)
        out = Path(argv[argv.index("--out") + 1])
        out.write_text(json.dumps({"passes": argv[argv.index("--passes") + 1]}))
        kwargs["stdout"].write(b"fake oracle ran\n")
        return subprocess.CompletedProcess(argv, 0)

    monkeypatch.setattr(command_studies.subprocess, "run", fake_run)
    code = reproduce_module.main(["--only", "orc", "--experiments", str(grids), "--results", str(results),
                                  "--cache", str(cache), "--workers", "2", "--no-progress"])
    assert code == 0
    (argv,) = calls
    assert argv[1:3] == ["-m", "ecolc_eval.studies.oracle_replay"]
    assert json.loads((results / "sub" / "orc.json").read_text()) == {"passes": "1"}
    assert (cache / "orc.log").read_text() == "fake oracle ran\n"
    info = json.loads((results / "reproduce_run.json").read_text())
    assert info["command"] == "earlier" and info["n_configs"] == 7
    assert info["study_runs"]["orc"]["exit_code"] == 0 and info["n_studies_failed"] == 0
    assert "Study orc, run by its own command" in (results / "REPORT.md").read_text()


def test_a_failing_command_study_is_reported_and_the_exit_code_says_so(grids, tmp_path, monkeypatch):
    monkeypatch.setattr(command_studies.subprocess, "run",
                        lambda argv, **kw: subprocess.CompletedProcess(argv, 2))
    code = reproduce_module.main(["--only", "orc", "--experiments", str(grids), "--results", str(tmp_path / "r"),
                                  "--cache", str(tmp_path / "c"), "--no-progress"])
    assert code == 1
    info = json.loads((tmp_path / "r" / "reproduce_run.json").read_text())
    assert info["study_runs"]["orc"]["error"].startswith("exit code 2")


def test_the_safety_study_run_through_the_registry_gives_the_committed_numbers(tmp_path):
    """A real child process (seconds: it reads a runs file): the registry's call of the
    committed controller_safety_study.json reproduces it."""
    (study,) = [e for e in registry() if e.name == "controller_safety_study"]
    results = tmp_path / "results"
    results.mkdir()
    (results / "shipped_default_100_runs.json").write_bytes((RESULTS / "shipped_default_100_runs.json").read_bytes())
    ran = command_studies.run_study(study, results, quick=False, workers=1, log_dir=tmp_path / "logs")
    assert ran["error"] is None, (tmp_path / "logs" / f"{study.name}.log").read_text()
    assert json.loads((results / study.output).read_text()) == json.loads((RESULTS / study.output).read_text())
