"""The paper's experiments (docs/method.md, Evaluation protocol): grid files plus how to read them.

Each experiment is a sweep file ``experiments/<name>.yaml`` (the grid format of
:mod:`ecolc_eval.grid`, with a ``quick:`` variant) and an :class:`Experiment` entry here
that says what to compare: the x axis, which controller is the treatment and which the
baseline on identical seeds, and the figure kind.

Configurations are *normalised* before they run (:func:`normalise`): parameters a
controller does not read are dropped (Krauss and GLOSA run no vehicle nodes; eco-nolc's
predictor ignores the ``lane_change.*`` parameters). So identical runs of different
experiments (eco-nolc at 70 % MPR and 1300 veh/h/lane appears in (i)-(v)) have one
cache key and run once. ``python -m ecolc_eval.sweep experiments/<name>.yaml`` runs the
grid without this step; its numbers are the same, only the cache entries differ.

Experiment (vii), the prediction RMSE table, has no grid here: it is read from
``results/accuracy.json`` (written by the accuracy evaluation) when that file exists.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

from ecolc_eval.grid import load_grid
from ecolc_eval.run_config import RunConfig, canonical_json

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


@dataclass(frozen=True)
class Experiment:
    """One experiment: its grid file's name, axis, comparisons and figure kind.

    ``kind``: ``pair`` (one point, per-seed bars), ``sweep`` (benefit vs x),
    ``travel_time`` (travel time per x), ``trajectory`` (recorded runs).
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

    @property
    def grid_file(self) -> str:
        return f"experiments/{self.name}.yaml"

    def x_display(self, x) -> str:
        """The x value as the figures and tables show it."""
        if x is None:
            return "-"
        return f"{x * self.x_scale:g}"


_LC_VS_NOLC = Comparison("eco-lc", "eco-nolc")
_PEERS = (Comparison("eco-lc", "krauss", paper=False), Comparison("eco-nolc", "krauss", paper=False),
          Comparison("glosa", "krauss", paper=False))

EXPERIMENTS = (
    Experiment("speed_control_vs_krauss", "i", "Speed control without LC prediction vs Krauss, "
               "70 % MPR, 1300 veh/h/lane", "pair",
               comparisons=(Comparison("eco-nolc", "krauss"), Comparison("glosa", "krauss", False),
                            Comparison("eco-nolc", "glosa", False))),
    Experiment("lc_threshold_sweep", "ii", "Energy benefit of LC prediction vs LC threshold, "
               "70 % MPR, 1300 veh/h/lane", "sweep", THRESHOLD_KEY, "LC model threshold",
               comparisons=(_LC_VS_NOLC,)),
    Experiment("volume_sweep", "iii", "Energy benefit of LC prediction vs traffic volume, "
               "threshold 2.5, 70 % MPR", "sweep", "volume_vphpl", "traffic volume [veh/h/lane]",
               comparisons=(_LC_VS_NOLC,) + _PEERS),
    Experiment("mpr_sweep", "iv", "Energy benefit of LC prediction vs MPR, threshold 2.5, "
               "1300 veh/h/lane", "sweep", "mpr", "MPR [%]", 100.0,
               comparisons=(_LC_VS_NOLC,) + _PEERS),
    Experiment("travel_time", "v", "Travel time per volume, eco-lc vs eco-nolc, 70 % MPR",
               "travel_time", "volume_vphpl", "traffic volume [veh/h/lane]",
               comparisons=(_LC_VS_NOLC,) + _PEERS),
    Experiment("trajectory", "vi", "Trajectory and speed of the CAV, eco-lc vs eco-nolc, "
               "70 % MPR, 1300 veh/h/lane", "trajectory",
               comparisons=(_LC_VS_NOLC,)),
    # Beyond the paper: (iii) at 1300 veh/h/lane under the paper's and the traction objective.
    Experiment("energy_objective", "iii-b", "eco-lc vs eco-nolc under both energy objectives "
               "(beyond the paper), 70 % MPR, 1300 veh/h/lane", "sweep",
               OBJECTIVE_KEY, "MPC energy objective",
               comparisons=(Comparison("eco-lc", "eco-nolc", paper=False),) + _PEERS),
    # Beyond the paper: the shipped controller and lane-change model on 100 seed pairs,
    # the source of REPORT.md's first paragraph (ecolc_eval.finding).
    Experiment("shipped_default_100", "S", "The shipped controller, eco-lc vs eco-nolc, Krauss "
               "and GLOSA (beyond the paper), 70 % MPR, 1300 veh/h/lane, 100 seed pairs", "pair",
               comparisons=(Comparison("eco-lc", "eco-nolc", paper=False),) + _PEERS),
)

BY_NAME = {e.name: e for e in EXPERIMENTS}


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
