from ecolc_common.schedule import is_due, on_grid, period_index


def test_cycles_are_due_once_per_period_on_the_time_grid():
    stamps = [0.5 * k for k in range(1, 13)]
    due, last = [], None
    for t in stamps:
        if is_due(t, last, 1.0):
            due.append(t)
            last = t
    assert due == [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert on_grid(3.0, 1.0) and not on_grid(3.5, 1.0) and on_grid(3.5, 0.5)
    assert period_index(2.9999999, 1.0) == 3   # float noise below the grid point counts as on it


def test_a_clock_restart_makes_a_cycle_due():
    assert is_due(1.0, 50.0, 1.0)
    assert not is_due(50.2, 50.0, 1.0)
