"""Graph detection without false alarms: bound sources that join the graph, start after
start, never raise an alarm, although discovery lists them without a name at first
(``tests/helpers/clean_starts.py``; 50 starts: ``bench/bench_clean_starts.py``)."""
from __future__ import annotations

import pytest

from helpers.clean_starts import watch_starts
from ecolc_system.domain_lease import lease_domain

pytestmark = pytest.mark.dds


def test_clean_starts_raise_no_alarm():
    with lease_domain(hint=61) as lease:
        result = watch_starts(5, lease.domain_id)
    assert result["starts"] == 5 and result["foreign"] == [] and result["alarms"] == 0, result
