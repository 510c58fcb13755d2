"""ecolc_system.demo: which controllers the demo runs beside the main one."""
import pytest

from ecolc_common.cli import UserError
from ecolc_system.demo import compared_controllers


def test_eco_lc_is_shown_beside_eco_nolc_and_krauss():
    # what lane-change prediction adds (eco-nolc) and the speed control's baseline (krauss)
    assert compared_controllers("auto", "eco-lc") == ["eco-nolc", "krauss"]
    assert compared_controllers("auto", "eco-nolc") == ["krauss"]
    assert compared_controllers("auto", "krauss") == []
    assert compared_controllers("none", "eco-lc") == []
    assert compared_controllers("glosa, krauss", "eco-lc") == ["glosa", "krauss"]


def test_an_unknown_controller_is_one_error():
    with pytest.raises(UserError, match="unknown controller"):
        compared_controllers("eco-lc,kraus", "eco-lc")
