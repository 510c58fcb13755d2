"""The graph started by hand from launch/ecolc.launch.yaml (tools/launch: one process per
node, lockstep) gives the numbers of the in-process graph `make demo` runs."""
from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

from ecolc_system.domain_lease import lease_domain
from ecolc_system.run_graph import run_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_by_hand_from_the_launch_file_equals_the_in_process_run(tmp_path):
    demo = run_scenario(None, "eco-lc", tmp_path / "in_process", record=False)
    assert demo.exit_code == 0
    with lease_domain(hint=17) as lease:
        env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain_id))
        proc = subprocess.run([str(ROOT / "tools" / "launch"), f"run_dir:={tmp_path / 'by_hand'}", "record:=false"],
                              env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    by_hand = json.loads((tmp_path / "by_hand" / "summary.json").read_text())
    # every node answered every step (the bridge's warning names the step and the answer)
    assert by_hand["bridge"]["lockstep_timeouts"] == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    for key in ("energy_road_load_J", "travel_time_s", "stops", "min_gap_m", "lane_changes_in_front", "collisions"):
        assert by_hand[key] == demo.summary[key], key
