"""Write config/<node>.yaml for the vehicle-side nodes from their declared parameters.

The defaults live in the code (the paper's values, in the core dataclasses); this
script writes them out as ROS 2 parameter files, so that `--params-file` users see
every tunable with its current default. Rerun after changing a default:

    source tools/env.sh && python tools/gen_config.py
"""
from pathlib import Path

import rclpy
import yaml
from rclpy.context import Context

from ecolc_controller.node import ControllerNode
from ecolc_estimator.node import EstimatorNode
from ecolc_predictor.node import PredictorNode

SKIP = {"use_sim_time", "start_type_description_service"}
ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=101)
    try:
        for cls, exe in ((EstimatorNode, "estimator"), (PredictorNode, "predictor"), (ControllerNode, "controller")):
            node = cls(context=ctx)
            params = {name: node.get_parameter(name).value for name in sorted(node._parameters) if name not in SKIP}
            params["use_sim_time"] = True
            name = node.get_name()
            node.destroy_node()
            path = ROOT / "config" / f"{exe}.yaml"
            header = (f"# Parameters of the {name} node; defaults are the code's (the paper's values).\n"
                      f"#   tools/run {name} {exe} --ros-args --params-file config/{exe}.yaml\n"
                      f"# Regenerate after changing a default: python tools/gen_config.py\n")
            path.write_text(header + yaml.safe_dump({name: {"ros__parameters": params}}, sort_keys=False))
            print(f"wrote {path.relative_to(ROOT)} ({len(params)} parameters)")
    finally:
        ctx.try_shutdown()


if __name__ == "__main__":
    main()
