"""sumo_bridge.drive_log: who drove the CAV, and when that is an error."""
from sumo_bridge.drive_log import DriveLog


def test_lockstep_counts_each_driver_and_a_sumo_step_is_an_error():
    log = DriveLog("external", lockstep=True)
    assert log.record(0.5, None, None) is True        # engaged at once: the first SUMO step is news
    assert log.record(1.0, None, None) is False       # ... and only the first
    log.record(1.5, 0.8, None)
    log.record(2.0, -2.0, "command_timeout")
    assert log.summary() == {"controller_steps": 1, "safe_action_steps": 1, "sumo_steps": 2,
                             "sumo_steps_after_engagement": 2}
    assert log.error().startswith("cav_mode external, but SUMO drove the CAV for 2 step(s)")
    assert "t=0.5 s" in log.error()


def test_realtime_allows_the_controller_its_first_answer():
    log = DriveLog("external", lockstep=False, grace_s=1.0)
    for t in (10.0, 10.5):                             # within 1 s of the CAV's appearance
        assert log.record(t, None, None) is False
    log.record(11.0, 0.3, None)
    assert log.error() is None and log.summary()["sumo_steps"] == 2
    assert log.record(11.5, None, None) is True        # at 1.5 s: after engagement
    assert log.summary()["sumo_steps_after_engagement"] == 1


def test_krauss_mode_is_sumo_by_request():
    log = DriveLog("krauss", lockstep=True)
    for t in (0.5, 1.0, 1.5):
        assert log.record(t, None, None) is False
    assert log.error() is None and log.summary()["sumo_steps"] == 3
