"""ecolc_estimator.measurements: V2V reports -> the UKF's measurement rows (eqs. eqvmeasure,
eqrhomeasure, coverage counts)."""
import numpy as np

from ecolc_estimator.ukf_core import TrafficUKF, UKFParams
from ecolc_model.params import CellModelParams
from ecolc_model.reports import VehicleReport

P = CellModelParams()
DX = P.cell_length_m


def test_measurement_count_changes_every_step_and_matches_the_reports():
    ukf = TrafficUKF(2, 57, P, UKFParams.paper())
    reps = [VehicleReport("a", 0, 100.0, 10.0, True, 20.0, 9.0),    # speed + leader + spacing
            VehicleReport("b", 1, 300.0, 12.0, False),               # speed only
            VehicleReport("c", 0, 125.0, 9.0, True, 80.0, 9.5),     # spacing 85 m > 60: no spacing
            VehicleReport("d", 5, 10.0, 3.0)]                        # lane outside the grid
    counts = []
    for sub in ([], reps[:1], reps[:2], reps):
        ukf.predict(0.5)
        counts.append(ukf.update(sub))
    # with all four: a -> speed + spacing (its leader at 125 m is the reporting CV "c",
    # whose speed is not used twice), b -> speed, c -> speed + leader speed, d -> nothing
    assert counts == [0, 3, 4, 5]
    m = ukf.last_measurements
    assert len(m) == 5 and m.is_spacing.sum() == 1
    np.testing.assert_allclose(m.z[m.is_spacing], [25.0])


def test_measurement_equations_interpolate_between_cell_centres():
    ukf = TrafficUKF(1, 10, P, UKFParams.paper())
    rho = np.linspace(0.01, 0.10, 10)[None, :]
    v = np.linspace(15.0, 6.0, 10)[None, :]
    ukf.reset(rho, v)
    m = ukf.build_measurements([VehicleReport("a", 0, 3.5 * DX, 0.0, True, 10.0, 0.0),
                                VehicleReport("b", 0, 6.0 * DX, 0.0)])
    h = m.h(ukf.x)
    # a at the centre of cell 3 -> v_3; leader at 3.5 dx + 15 m = centre of cell 4 -> v_4
    # b on the boundary of cells 5/6 -> mean of v_5 and v_6 (eq. eqvmeasure)
    speeds = h[~m.is_spacing]
    np.testing.assert_allclose(np.sort(speeds), np.sort([v[0, 3], v[0, 4], 0.5 * (v[0, 5] + v[0, 6])]))
    # spacing midpoint at 3.5 dx + 7.5 m = boundary 3/4 -> mean of 1/rho_3 and 1/rho_4 (eqrhomeasure)
    np.testing.assert_allclose(h[m.is_spacing], [0.5 / rho[0, 3] + 0.5 / rho[0, 4]])


def test_long_spacing_is_clipped_and_read_as_a_density():
    # a 90 m spacing is evidence of sparse traffic: clipped to max_spacing_m, not dropped
    p = UKFParams(coverage_std_veh=0.0)
    ukf = TrafficUKF(1, 20, P, p)
    m = ukf.build_measurements([VehicleReport("a", 0, 30.0, 10.0, True, 85.0, 10.0)])
    dens = m.is_density
    np.testing.assert_allclose(m.z[dens], [1.0 / p.max_spacing_m])
    # linear in rho ("density" form of eq. eqrhomeasure): h is the interpolated density
    rho = np.linspace(0.0, 0.05, 20)[None, :]
    ukf.reset(rho, 10.0)
    h = m.h(ukf.x)[dens]
    mid = 30.0 + 45.0                                      # midpoint of the two fronts
    np.testing.assert_allclose(h, np.interp(mid, DX * (np.arange(20) + 0.5), rho[0]))
    paper = TrafficUKF(1, 20, P, UKFParams.paper()).build_measurements(
        [VehicleReport("a", 0, 30.0, 10.0, True, 85.0, 10.0)])
    assert not paper.is_spacing.any()                      # the paper's form drops it


def test_coverage_counts_the_cells_the_reports_determine():
    ukf = TrafficUKF(1, 10, P)
    # a at 20 m sees its leader at 50 m; b at 80 m sees nothing within 150 m
    reps = [VehicleReport("a", 0, 20.0, 10.0, True, 25.0, 10.0), VehicleReport("b", 0, 80.0, 12.0)]
    m = ukf.build_measurements(reps)
    counts = m.is_density & (m.scale == DX)
    cell = m.cell[counts] + m.lam[counts].astype(int)
    got = dict(zip(cell.tolist(), m.z[counts].tolist()))
    tight = m.r_var[counts] == ukf.params.coverage_std_veh ** 2
    covered = dict(zip(cell[tight].tolist(), m.z[counts][tight].tolist()))
    # [13, 57] and [73, 150] are known (7 m around every front): whole cells 1, 2, 5..9
    assert covered == {1: 1.0, 2: 0.0, 5: 1.0, 6: 0.0, 7: 0.0, 8: 0.0, 9: 0.0}
    # the other cells get the weak pull to the empty-road prior
    assert {c: got[c] for c in (0, 3, 4)} == {0: 0.0, 3: 0.0, 4: 0.0}
    assert np.all(m.r_var[counts][~tight] == ukf.params.uncovered_std_veh ** 2)
    # the spacing of a (midpoint 35 m, a covered cell) is not used twice
    assert not (m.is_density & (m.scale == 1.0)).any()
    # a leader part that validation dropped does not mean "free road ahead"
    dropped = [reps[0], VehicleReport("b", 0, 80.0, 12.0, leader_dropped=True)]
    m2 = ukf.build_measurements(dropped)
    c2 = m2.is_density & (m2.scale == DX) & (m2.r_var == ukf.params.coverage_std_veh ** 2)
    assert set((m2.cell[c2] + m2.lam[c2].astype(int)).tolist()) == {1, 2}   # b: only [73, 87]
    # and the filter follows the counts
    ukf.reset(0.02, 12.0)
    for _ in range(6):
        ukf.predict(0.5)
        ukf.update([VehicleReport("a", 0, 20.0, 0.0, True, 25.0, 0.0), VehicleReport("b", 0, 80.0, 0.0)])
    np.testing.assert_allclose(ukf.rho[0, [1, 2, 6, 7]] * DX, [1.0, 0.0, 0.0, 0.0], atol=0.15)
