"""The registry of studies: every sweep file ``experiments/<name>.yaml``, and how to read it.

Each file is a grid (the format of :mod:`ecolc_eval.runner.sweep_file`, with a ``quick:`` variant)
and a ``study:`` block that says what it is and what to compare, or, for a study that runs a
command of its own (the kinds of :data:`~ecolc_eval.studies.command_studies.COMMAND_KINDS`:
accuracy, safety, filter, lc_calibration, lc_closed_loop, mandatory_calibration,
entrant_fit, oracle), only a ``study:`` block with that command's ``arguments``
(:mod:`ecolc_eval.studies.command_studies` describes them)::

    study:
      kind: sweep                 # pair | sweep | travel_time | trajectory: make reproduce
                                  # runs it and reports it in REPORT.md; pareto | tuning |
                                  # runs: make reproduce runs it and writes its runs file
                                  # (and Pareto table); a command kind: reproduce --only
                                  # NAME runs it (make reproduce too for accuracy and
                                  # safety); pre_declared: fixed before its first run,
                                  # run by its own command
      roman: iii                  # its label in the tables
      title: "Energy benefit of LC prediction vs traffic volume, ..."
      order: 3                    # its place in REPORT.md
      x: {key: volume_vphpl, label: "traffic volume [veh/h/lane]", scale: 1.0}
      comparisons:                # treatment vs baseline on identical seeds
        - {treatment: eco-lc, baseline: eco-nolc}               # the paper reports it
        - {treatment: glosa, baseline: krauss, paper: false}    # a peer
      plot_seed: 1                # trajectory: the seed whose runs are drawn
      runs_file: true             # a reported study also writes results/<name>_runs.json
                                  # (the runs, as sweep --output writes them) for other studies
      time_space: true            # runs: a time-space PNG per recorded run,
                                  # results/time_space_<controller>_seed<seed>.png
      command: "python -m ..."    # how the study runs by hand (pre_declared: required)

:func:`registry` reads them all; :func:`reproduced` are the ones ``make reproduce`` runs
(the grid kinds and the command kinds marked ``in_reproduce``); :func:`runnable` those
``--only NAME`` and ``--all`` run (every kind but ``pre_declared``).

Configurations are *normalised* before they run (:func:`normalise`): parameters a
controller does not read are dropped (Krauss and GLOSA run no vehicle nodes; eco-nolc's
predictor ignores the ``lane_change.*`` parameters). So identical runs of different
experiments (eco-nolc at 70 % MPR and 1300 veh/h/lane appears in (i)-(v)) have one
cache key and run once. ``python -m ecolc_eval.sweep experiments/<name>.yaml`` runs the
grid without this step; its numbers are the same, only the cache entries differ.

Experiment (vii), the prediction RMSE table, has no grid: it is the study
``experiments/accuracy.yaml`` (kind accuracy), whose ``results/accuracy.json`` REPORT.md
reads when that file exists.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import yaml

from ecolc_common.cli import UserError
from ecolc_eval.studies.command_studies import COMMAND_KINDS
from ecolc_eval.runner.sweep_file import load_grid
from ecolc_eval.runner.run_config import RunConfig, canonical_json

THRESHOLD_KEY = "node_params.PredictorNode.lane_change.threshold"
OBJECTIVE_KEY = "node_params.ControllerNode.mpc.energy_objective"

@lru_cache(maxsize=None)
def nodes_read(controller: str) -> tuple | None:
    """Node classes whose parameters a run of ``controller`` reads: the nodes the launch
    file starts for it (launch/ecolc.launch.yaml, recorder aside); None: not a controller."""
    from ecolc_system.launch_file import load_launch, node_class
    from ecolc_system.run_graph import CONTROLLERS, launch_args

    if controller not in CONTROLLERS:
        return None
    return tuple(node_class(spec).__name__ for spec in load_launch(args=launch_args(controller, record=False)).nodes)

#: Parameter-name prefixes a node ignores under a controller (eco-nolc: LC model off).
PARAMS_IGNORED = {"eco-nolc": {"PredictorNode": ("lane_change.",)}}


@dataclass(frozen=True)
class Comparison:
    """Treatment vs baseline on identical seeds; ``paper``: the paper reports it."""
    treatment: str
    baseline: str
    paper: bool = True


#: Study kinds ``make reproduce`` runs and reports (``ecolc_eval.report.results``, ``figures``,
#: ``report``): one point with per-seed bars, benefit vs x, travel time per x, recorded runs.
REPORT_KINDS = ("pair", "sweep", "travel_time", "trajectory")
#: Study kinds ``make reproduce`` runs and writes as files of their own: a Pareto table
#: (``ecolc_eval.studies.pareto``) over a controller parameter, a tuning grid (the same table, on
#: tuning seeds), runs kept as a runs file for other studies.
TABLE_KINDS = ("pareto", "tuning", "runs")
#: ``pre_declared``: fixed before its first run (seeds, comparisons, power check), and run by
#: its own ``study.command`` (hours of CPU), never by ``reproduce``.
OTHER_KINDS = TABLE_KINDS + tuple(COMMAND_KINDS) + ("pre_declared",)
STUDY_KEYS = ("kind", "roman", "title", "order", "x", "comparisons", "plot_seed", "command",
              "runs_file", "time_space", "arguments", "output", "report_section")
#: Keys of a study block that only a command kind takes.
COMMAND_KEYS = ("arguments", "output", "report_section")
X_KEYS = ("key", "label", "scale")


@dataclass(frozen=True)
class Experiment:
    """One study of the registry: its sweep file's ``study:`` block.

    ``kind``: one of :data:`REPORT_KINDS` or :data:`OTHER_KINDS`; ``roman``: its label in
    the tables ((i)-(vi) are the paper's experiments); ``order``: its place in REPORT.md;
    ``x_key``: the grid axis the comparisons run over (``sweep`` and ``travel_time``);
    ``command``: how a study of another kind is run; ``arguments`` (name, value pairs),
    ``output`` (its results file under ``results/``) and ``report_section`` (an oracle
    study rewrites its section of REPORT.md): a command kind's call
    (:func:`ecolc_eval.studies.command_studies.command_line`).
    """
    name: str
    roman: str
    title: str
    kind: str
    x_key: str | None = None
    x_label: str = ""
    x_scale: float = 1.0          # display factor (MPR 0..1 -> %)
    comparisons: tuple[Comparison, ...] = ()
    plot_seed: int = 1            # trajectory: the seed whose runs are drawn
    order: int = 100
    command: str = ""
    runs_file: bool = False       # a reported study: also results/<name>_runs.json
    time_space: bool = False      # a runs study: the time-space diagram of each recorded run
    arguments: tuple = ()
    output: str = ""
    report_section: bool = True

    @property
    def grid_file(self) -> str:
        return f"experiments/{self.name}.yaml"

    @property
    def runs_a_command(self) -> bool:
        """It runs a command of its own (no grid; :mod:`ecolc_eval.studies.command_studies`)."""
        return self.kind in COMMAND_KINDS

    @property
    def runnable(self) -> bool:
        """``reproduce --only NAME`` (and ``--all``) runs it: every kind but ``pre_declared``."""
        return self.kind != "pre_declared"

    @property
    def reproduced(self) -> bool:
        """``make reproduce`` runs it."""
        return self.kind in REPORT_KINDS + TABLE_KINDS or (
            self.runs_a_command and COMMAND_KINDS[self.kind].in_reproduce)

    @property
    def reported(self) -> bool:
        """It has a results document and a section in REPORT.md."""
        return self.kind in REPORT_KINDS


class RegistryError(UserError):
    """A sweep file whose ``study:`` block is missing or malformed; the message names it."""


def study_from_spec(name: str, study) -> Experiment:
    """The :class:`Experiment` a file's ``study:`` block declares."""
    if not isinstance(study, dict):
        raise RegistryError(f"experiments/{name}.yaml: a 'study:' mapping is required "
                            f"(kind: one of {', '.join(REPORT_KINDS + OTHER_KINDS)})")
    unknown = sorted(set(study) - set(STUDY_KEYS))
    kind = study.get("kind")
    if unknown or kind not in REPORT_KINDS + OTHER_KINDS:
        raise RegistryError(f"experiments/{name}.yaml: study: unknown key {unknown[0]!r}" if unknown
                            else f"experiments/{name}.yaml: study.kind {kind!r} is not one of "
                                 f"{', '.join(REPORT_KINDS + OTHER_KINDS)}")
    x = study.get("x") or {}
    if sorted(set(x) - set(X_KEYS)):
        raise RegistryError(f"experiments/{name}.yaml: study.x takes {', '.join(X_KEYS)}")
    comparisons = []
    for entry in study.get("comparisons") or ():
        if not (isinstance(entry, dict) and {"treatment", "baseline"} <= set(entry)
                and set(entry) <= {"treatment", "baseline", "paper"}):
            raise RegistryError(f"experiments/{name}.yaml: a comparison is "
                                f"{{treatment, baseline, paper (optional, default true)}}, got {entry!r}")
        comparisons.append(Comparison(entry["treatment"], entry["baseline"], bool(entry.get("paper", True))))
    if kind == "pre_declared" and not study.get("command"):
        raise RegistryError(f"experiments/{name}.yaml: a {kind} study names its command")
    return Experiment(name, str(study.get("roman", "")), str(study.get("title", name)), kind,
                      x.get("key"), str(x.get("label", "")), float(x.get("scale", 1.0)),
                      tuple(comparisons), int(study.get("plot_seed", 1)), int(study.get("order", 100)),
                      str(study.get("command", "")), bool(study.get("runs_file", False)),
                      bool(study.get("time_space", False)),
                      *command_call(name, kind, study))


def command_call(name: str, kind: str, study: dict) -> tuple[tuple, str, bool]:
    """(arguments, output, report_section) of a command kind's study block; () for the others,
    which must not set them."""
    if kind not in COMMAND_KINDS:
        extra = sorted(set(study) & set(COMMAND_KEYS))
        if extra:
            raise RegistryError(f"experiments/{name}.yaml: study.{extra[0]} is for the command kinds "
                                f"({', '.join(COMMAND_KINDS)}), not {kind}")
        return (), "", True
    arguments = study.get("arguments") or {}
    scalar = (str, int, float, bool)
    if not (isinstance(arguments, dict) and all(
            isinstance(k, str) and (isinstance(v, scalar) or isinstance(v, list) and all(isinstance(i, scalar) for i in v))
            for k, v in arguments.items())):
        raise RegistryError(f"experiments/{name}.yaml: study.arguments is a mapping of option names to "
                            f"values or lists of values, got {arguments!r}")
    output = str(study.get("output", f"{name}.json"))
    if Path(output).is_absolute() or ".." in Path(output).parts:
        raise RegistryError(f"experiments/{name}.yaml: study.output is a file under results/, got {output!r}")
    args = tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in arguments.items())
    return args, output, bool(study.get("report_section", True))


def registry(directory: Path | None = None) -> tuple[Experiment, ...]:
    """Every study of ``experiments/``, in REPORT.md's order (then by name)."""
    directory = directory or experiments_dir()
    studies = []
    for path in sorted(directory.glob("*.yaml")):
        spec = yaml.safe_load(path.read_text()) or {}
        studies.append(study_from_spec(path.stem, spec.get("study")))
    return tuple(sorted(studies, key=lambda e: (e.order, e.name)))


def reproduced(directory: Path | None = None) -> tuple[Experiment, ...]:
    """The studies ``make reproduce`` runs, in order."""
    return tuple(e for e in registry(directory) if e.reproduced)


def runnable(directory: Path | None = None) -> tuple[Experiment, ...]:
    """The studies ``reproduce --only NAME`` and ``--all`` run, in order."""
    return tuple(e for e in registry(directory) if e.runnable)


def by_name(directory: Path | None = None) -> dict[str, Experiment]:
    return {e.name: e for e in registry(directory)}


def experiments_dir() -> Path:
    """``experiments/`` of the checkout (or of the current folder)."""
    from ecolc_common.checkout import project_root

    return (project_root() or Path.cwd()) / "experiments"


def normalise(config: RunConfig) -> RunConfig:
    """``config`` without the node parameters its controller does not read."""
    read = nodes_read(config.controller)
    if read is None:
        return config
    ignored = PARAMS_IGNORED.get(config.controller, {})
    node_params = {}
    for node, params in config.node_params.items():
        if node not in read:
            continue
        kept = {k: v for k, v in params.items() if not k.startswith(ignored.get(node, ()))}
        if kept:
            node_params[node] = kept
    if node_params == dict(config.node_params):
        return config
    return replace(config, node_params=node_params)


def load_configs(experiment: Experiment, quick: bool = False,
                 directory: Path | None = None) -> list[RunConfig]:
    """The experiment's normalised run configurations, each once, in grid order."""
    path = (directory or experiments_dir()) / f"{experiment.name}.yaml"
    seen, configs = set(), []
    for config in load_grid(path, quick=quick):
        config = normalise(config)
        key = canonical_json(config.to_dict())
        if key not in seen:
            seen.add(key)
            configs.append(config)
    return configs
