"""plot_run: lane runs of a vehicle and a figure from plain data (no bag needed)."""
from ecolc_eval.report.plot_run import _lane_segments, plot


def test_lane_segments_break_at_each_lane_change():
    rec = {"t": [0, 1, 2, 3, 4], "x": [0, 10, 20, 30, 40], "lane": [0, 0, 1, 0, 0]}
    assert _lane_segments(rec, 0) == [([0, 1], [0, 10]), ([3, 4], [30, 40])]
    assert _lane_segments(rec, 1) == [([2], [20])]


def test_plot_writes_a_png(tmp_path):
    run = {"vehicles": {"cav": {"type": 3, "t": [0, 1, 2], "x": [0, 10, 20], "lane": [1, 1, 1],
                                "v": [10, 10, 10]},
                        "hv0": {"type": 0, "t": [0, 1, 2], "x": [30, 40, 50], "lane": [0, 1, 1],
                                "v": [10, 10, 10]}},
           "cav_id": "cav", "stop_line_m": 45.0, "signal": [(0.5, 1.0, "yellow"), (1.0, 2.0, "red")],
           "predicted": [(1.0, 40.0, 1)]}
    summary = {"cut_ins": [{"time_s": 1.0, "position_m": 40.0, "to_lane": 1}]}
    out = plot(run, summary, tmp_path / "ts.png", title="test")
    assert out.is_file() and out.stat().st_size > 10_000


def test_title_names_controller_seed_energy_and_travel_time():
    from ecolc_eval.report.plot_run import title_text

    assert title_text("eco-lc", 1, {"energy_road_load_J": 211829.9, "travel_time_s": 53.37}) == \
        "eco-lc, seed 1: 211.8 kJ road load, travel time 53.4 s"
    assert title_text("krauss", 7, {"energy_road_load_J": None}) == "krauss, seed 7"


def test_predicted_cut_ins_sit_on_the_entrants_own_path():
    from ecolc_eval.report.plot_run import _predicted_points

    run = {"vehicles": {"hv0": {"type": 0, "t": [0, 1, 2], "x": [30, 40, 50], "lane": [0, 1, 1], "v": [10] * 3}},
           "predicted": [(0.5, 99.0, 1, "hv0", 0.4), (1.5, 70.0, 1, "ghost", 0.3), (1.0, 60.0, 1)]}
    # at 0.5 s hv0 is still in lane 0, at 35 m (not at the predicted 99 m)
    assert _predicted_points(run, 0) == [(0.5, 35.0, 0.4, "hv0")]
    # an entrant the ground truth does not know stays at its predicted position in the target lane
    assert _predicted_points(run, 1) == [(1.5, 70.0, 0.3, "ghost"), (1.0, 60.0, None, None)]


def test_position_axis_stays_on_the_road():
    from ecolc_eval.report.plot_run import position_limits

    cav = {"x": [10.0, 880.0]}
    assert position_limits(cav, {"road_m": (0.0, 900.0)}) == (0.0, 900.0)
    assert position_limits(cav, None) == (-40.0, 1030.0)


def test_road_marks_from_the_run_folder(tmp_path):
    import shutil
    from pathlib import Path

    from ecolc_eval.report.plot_run import road_marks

    (tmp_path / "sumo").mkdir()
    shutil.copy(Path(__file__).resolve().parents[2] / "scenarios" / "default.yaml", tmp_path / "sumo" / "scenario.yaml")
    assert road_marks(tmp_path, {"segment_m": [150.0, 850.0]}) == {
        "segment_m": (150.0, 850.0), "road_m": (0.0, 900.0), "v2i_start_m": 150.0}


def test_plot_run_takes_a_bag_stored_elsewhere(tmp_path, capsys):
    from rclpy.serialization import serialize_message

    from ecolc_bag.bag_writer import BagWriter
    from ecolc_eval.report.plot_run import main
    from ecolc_msgs.msg import GroundTruth, VehicleTruth

    bag = tmp_path / "elsewhere" / "bag"
    with BagWriter(bag) as writer:
        writer.add_topic("/sim/ground_truth", "ecolc_msgs/msg/GroundTruth")
        for k in range(5):
            msg = GroundTruth()
            msg.header.stamp.sec = k
            msg.vehicles = [VehicleTruth(vehicle_id="cav", vehicle_type=VehicleTruth.TYPE_CAV, lane=0,
                                         position_m=10.0 * k, speed_mps=10.0)]
            writer.write("/sim/ground_truth", serialize_message(msg), log_time_ns=k * 10**9)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "summary.json").write_text('{"cav_mode": "krauss", "scenario": {"seed": 4}, '
                                          '"energy_road_load_J": 1000.0, "travel_time_s": 4.0}')
    assert main([str(run_dir), "--bag", str(bag)]) == 0 and (run_dir / "time_space.png").is_file()
    assert main(["--bag", str(bag)]) == 0 and (bag.parent / "time_space.png").is_file()
    assert main(["--bag", str(tmp_path / "none")]) == 2
    assert "no recorded bag" in capsys.readouterr().err
    from ecolc_eval.report.plot_run import controller_of

    assert controller_of(run_dir, {"cav_mode": "krauss"}, bag) == "krauss"
