"""sumo_bridge.interventions: interventions are runs of filtered/fallback commands."""
from sumo_bridge.interventions import InterventionLog


def test_runs_are_counted_once_under_their_first_cause():
    log = InterventionLog()
    for mode, cause in ((3, "engagement"), (1, "no_plan"), (0, ""), (2, ""), (3, "stopping_room"),
                        (3, "hold_leader"), (0, ""), (1, "prediction_stale")):
        log.observe(mode, cause)
    d = log.as_dict()
    assert d["safety_interventions"] == 3
    assert d["safety_interventions_by_cause"] == {"engagement": 1, "prediction_stale": 1,
                                                  "stopping_room": 1}
    assert d["safety_intervention_steps_by_cause"]["hold_leader"] == 1
    assert d["controller_mode_steps"] == {"fallback": 2, "filtered": 3, "hold": 1, "optimal": 2}


def test_a_clean_run_has_none():
    log = InterventionLog()
    for k in range(10):
        log.observe(k % 2 * 2, "")
    assert log.as_dict()["safety_interventions"] == 0
