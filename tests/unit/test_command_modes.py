"""ecolc_common.command_modes: the mode table matches the message's constants."""
from ecolc_common.command_modes import INTERVENING_MODES, MODE_NAMES
from ecolc_msgs.msg import AccelCommand


def test_names_match_the_message_constants():
    assert MODE_NAMES == {AccelCommand.MODE_OPTIMAL: "optimal", AccelCommand.MODE_FALLBACK: "fallback",
                          AccelCommand.MODE_HOLD: "hold", AccelCommand.MODE_FILTERED: "filtered"}
    assert set(INTERVENING_MODES) == {"filtered", "fallback"}
