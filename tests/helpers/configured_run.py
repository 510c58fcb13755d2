"""One short eco-nolc run of the default scenario with extra node parameters, in a
process of its own (so that a test reads the nodes' log lines on stderr):

    python tests/helpers/configured_run.py RUN_DIR '{"SumoBridge": {"auth_key_file": ""}}'

The graph's per-launch key is made by ``run_scenario``; ``"@other"`` as a value is
replaced by the path of a second, different key in RUN_DIR's parent. Prints the
summary's path on stdout.
"""
import json
import sys
from pathlib import Path

from ecolc_common.msg_auth import generate_key_file
from ecolc_system.run_graph import run_scenario

TINY = {"simulation.end_s": 120, "demand.window_s": 10, "demand.volumes_vphpl": [400, 400]}


def main() -> int:
    run_dir, params = Path(sys.argv[1]), json.loads(sys.argv[2])
    other = run_dir.parent / "other.key"
    if not other.exists():
        generate_key_file(other)
    params = {cls: {k: (str(other) if v == "@other" else v) for k, v in p.items()} for cls, p in params.items()}
    run_scenario(None, "eco-nolc", run_dir, record=False, overrides=TINY, node_params=params)
    print(run_dir / "summary.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
