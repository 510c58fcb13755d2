"""ecolc_estimator.estimator_core: one estimation cycle (report filter + UKF) with its time bookkeeping."""
import math
from collections import Counter

from ecolc_estimator.estimator_core import EstimatorCore
from ecolc_model.grid import CellGrid
from ecolc_model.reports import V2VReport


def test_a_cycle_filters_reports_counts_the_drops_and_says_when_it_only_predicted():
    core = EstimatorCore(CellGrid.covering(2, 150.0, 15.0))
    assert core.n_cells == 10                                   # 150 m of 15 m cells
    good = V2VReport("a", 0, 50.0, 10.0, 0.0, 10.0, False, math.nan, math.nan)
    bad = V2VReport("b", 5, 50.0, 10.0, 0.0, 10.0, False, math.nan, math.nan)   # no lane 5
    est = core.cycle(10.0, [good, bad])
    assert est.rejected == Counter(lane_out_of_range=1) and est.n_measurements >= 1
    assert not est.predict_only and not est.reset and est.rho_veh_per_m.shape == (2, 10)
    est = core.cycle(10.5, [])
    assert est.predict_only and est.n_measurements == 0 and not est.reset
    est = core.cycle(41.0, [])                                  # 30.5 s of silence > max_gap_s: afresh
    assert est.reset and core.n_resets == 1


def test_a_replaced_filter_is_freed_at_once_without_the_cycle_collector():
    """A clock restart replaces the filter; with no reference cycle through the filter's
    process-model closures it is freed when dropped (before: only by a full gc pass,
    which let a long-lived estimator grow ~20 MB per simulated hour of short episodes)."""
    import gc
    import weakref

    from ecolc_estimator.estimator_core import EstimatorCore

    core = EstimatorCore(CellGrid.covering(2, 850.0, 15.0))
    core.cycle(10.0, [])
    old_filter = weakref.ref(core.ukf)
    gc.disable()
    try:
        est = core.cycle(1.0, [])            # time went backwards: a new filter
        assert est.reset and core.ukf is not None
        assert old_filter() is None
    finally:
        gc.enable()
