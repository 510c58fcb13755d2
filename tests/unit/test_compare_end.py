"""ecolc_system.compare: answers to the recording's last step are not "extra"."""
from ecolc_msgs.msg import TrafficState

from ecolc_system.compare import compare_topic
from ecolc_system.open_loop_bag import ESTIMATE

S = 1_000_000_000


def test_new_answers_at_the_recordings_last_step_are_listed_not_compared():
    rec = {t * S: TrafficState() for t in (1, 2)}
    new = {t * S: TrafficState() for t in (1, 2, 3)}
    report = compare_topic(ESTIMATE, rec, new, 1e-9, end_ns=3 * S)
    assert report["identical"] and report["extra_in_new"] == 0 and report["after_recording_end_stamps_s"] == [3.0]
    # before the last step an extra answer is a difference, as is any without a known end
    assert not compare_topic(ESTIMATE, rec, new, 1e-9, end_ns=4 * S)["identical"]
    assert not compare_topic(ESTIMATE, rec, new, 1e-9)["identical"]
    # a missing answer at the last step is still missing
    assert not compare_topic(ESTIMATE, new, rec, 1e-9, end_ns=3 * S)["identical"]
