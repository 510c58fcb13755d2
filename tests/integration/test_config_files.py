"""The shipped parameter files load into their nodes and name only declared parameters."""
from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.context import Context

from ecolc_controller.node import ControllerNode
from ecolc_estimator.node import EstimatorNode
from ecolc_predictor.node import PredictorNode
from sumo_bridge.node import SumoBridge

CONFIG = Path(__file__).resolve().parents[2] / "config"


@pytest.mark.parametrize("file, node_class", [("estimator.yaml", EstimatorNode), ("predictor.yaml", PredictorNode),
                                              ("controller.yaml", ControllerNode), ("bridge.yaml", SumoBridge)])
def test_params_file_is_taken_by_the_node(file, node_class, tmp_path):
    path = CONFIG / file
    (name, body), = yaml.safe_load(path.read_text()).items()
    params = body["ros__parameters"]
    context = Context()
    rclpy.init(context=context, domain_id=100,
               args=["--ros-args", "--params-file", str(path), "-p", f"run_dir:={tmp_path}"]
               if node_class is SumoBridge else ["--ros-args", "--params-file", str(path)])
    try:
        node = node_class(context=context)
        assert node.get_name() == name
        for key, value in params.items():
            assert node.has_parameter(key), f"{file}: {key} is not a parameter of {name}"
            got = node.get_parameter(key).value
            if key != "run_dir" and not (got != got and value != value):   # NaN == NaN here
                assert got == value, key
        node.destroy_node()
    finally:
        context.try_shutdown()
