"""The one true-lane-change type and its JSON file (ecolc_model.lane_change_truth)."""
import pytest

from ecolc_model.lane_change_truth import TrueLaneChange, lane_changes_from_json, lane_changes_to_json

#: A ``lane_changes.json`` as the bridge wrote it before the type existed (a list of dicts).
OLD_FILE = ('[{"time_s": 12.25, "vehicle_id": "f0.3", "from_lane": 0, "to_lane": 1, "speed_mps": 11.5, '
            '"position_m": 140.0}, {"time_s": 30.75, "vehicle_id": "cav", "from_lane": 1, "to_lane": 0, '
            '"speed_mps": 9.0, "position_m": 402.5}]\n')


def test_an_old_file_reads_and_writes_back_byte_for_byte():
    events = lane_changes_from_json(OLD_FILE)
    assert events == [TrueLaneChange(12.25, 140.0, 0, 1, 11.5, "f0.3"),
                      TrueLaneChange(30.75, 402.5, 1, 0, 9.0, "cav")]
    assert lane_changes_to_json(events) == OLD_FILE


def test_from_dict_converts_the_field_types_and_ignores_extra_keys():
    e = TrueLaneChange.from_dict({"time_s": "1.5", "vehicle_id": 7, "from_lane": 1.0, "to_lane": "0",
                                  "speed_mps": 3, "position_m": 20, "note": "x"})
    assert e == TrueLaneChange(1.5, 20.0, 1, 0, 3.0, "7")
    assert isinstance(e.from_lane, int) and isinstance(e.position_m, float)


@pytest.mark.parametrize("bad, says", [
    ([1.0], "not a mapping"),
    ({"time_s": 1.0}, "lacks from_lane, position_m, speed_mps, to_lane, vehicle_id"),
    ({"time_s": "soon", "vehicle_id": "a", "from_lane": 0, "to_lane": 1, "speed_mps": 1.0, "position_m": 2.0},
     "wrong type"),
])
def test_a_malformed_lane_change_is_a_clear_error(bad, says):
    with pytest.raises(ValueError, match=says):
        TrueLaneChange.from_dict(bad[0] if isinstance(bad, list) else bad)


def test_a_file_that_is_not_a_list_is_refused():
    with pytest.raises(ValueError, match="holds a list"):
        lane_changes_from_json('{"time_s": 1.0}')
