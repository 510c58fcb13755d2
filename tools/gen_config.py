"""Write config/<node>.yaml for the nodes from their declared parameters.

The defaults live in the code (the paper's values, in the nodes' parameter
dataclasses); this script writes them out as ROS 2 parameter files, so that
`--params-file` users see every tunable with its current default (what each one means,
its unit and range: config/schema/<node>.yaml). The nodes and their parameter files
come from launch/ecolc.launch.yaml; a file that does not start with the generated
header is left alone. Every node but the clock's source (the bridge, which publishes
/clock) follows /clock: `use_sim_time: true`. Rerun after changing a default:

    source tools/env.sh && python tools/gen_config.py [--check]

`--check` writes nothing and exits 1 when a file differs from what it would write.
"""
import os
import sys
import tempfile
from pathlib import Path

import rclpy
import yaml
from rclpy.context import Context

from ecolc_system.launch_file import load_launch, node_class

SKIP = {"use_sim_time", "start_type_description_service"}
ROOT = Path(__file__).resolve().parent.parent
MARKER = "defaults are the code's"


def generated_text(node, exe: str, path: Path) -> str:
    """The parameter file of one (already built) node."""
    params = {name: node.get_parameter(name).value for name in sorted(node._parameters) if name not in SKIP}
    if not any(pub.topic_name == "/clock" for pub in node.publishers):
        params["use_sim_time"] = True
    name = node.get_name()
    rel = path.relative_to(ROOT)
    header = (f"# Parameters of the {name} node; {MARKER} (the paper's values).\n"
              f"#   tools/run {name} {exe} --ros-args --params-file {rel}\n"
              f"# Regenerate after changing a default: python tools/gen_config.py\n")
    return header + yaml.safe_dump({name: {"ros__parameters": params}}, sort_keys=False)


def main(argv=None) -> int:
    check = "--check" in (sys.argv[1:] if argv is None else argv)
    # a bridge makes its run folder when it is built: a throw-away one here
    runs = tempfile.TemporaryDirectory(prefix="gen_config-")
    os.environ["ECOLC_RUNS"] = runs.name
    ctx = Context()
    rclpy.init(context=ctx, domain_id=101)
    stale = []
    try:
        for spec in load_launch().nodes:
            for path in spec.param_files:
                if path.exists() and MARKER not in path.read_text().splitlines()[0]:
                    continue          # written by hand
                node = node_class(spec)(context=ctx)
                text = generated_text(node, spec.exec, path)
                node.destroy_node()
                if check:
                    if not path.exists() or path.read_text() != text:
                        stale.append(str(path.relative_to(ROOT)))
                    continue
                path.write_text(text)
                print(f"wrote {path.relative_to(ROOT)}")
    finally:
        ctx.try_shutdown()
        runs.cleanup()
    if stale:
        print("out of date (run python tools/gen_config.py): " + ", ".join(stale), file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
