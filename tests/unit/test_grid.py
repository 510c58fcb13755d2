"""Unit tests of src/ecolc_model/ecolc_model/grid.py (no rclpy).

Cell index of a position and the linear interpolation of cell values at a position
(eqs. eqvmeasure, eqrhomeasure), with the centre (offset 0.5) and the paper's
upstream-edge (offset 0.0) conventions; the numbers are worked out in the comments.
"""
import numpy as np
import pytest

from ecolc_model.grid import CellGrid, cell_index, interp_field, interp_weights

DX = 10.0


# ---------------------------------------------------------------- cell_index
def test_cell_index_inside_on_boundaries_before_and_beyond():
    # origin 100 m, cells of 15 m: cell j covers [100 + 15 j, 100 + 15 (j + 1))
    x = np.array([100.0, 114.999, 115.0, 129.0, 99.9, 85.0, 70.0, 250.0, 1000.0])
    # 100 -> 0; 114.999 -> 0; 115 -> 1 (a boundary belongs to the downstream cell);
    # 129 -> floor(29/15) = 1; 99.9 -> floor(-0.1/15) = -1; 85 -> -1; 70 -> -2;
    # 250 -> 150/15 = 10; 1000 -> floor(900/15) = 60
    j = cell_index(x, 100.0, 15.0)
    assert j.tolist() == [0, 0, 1, 1, -1, -1, -2, 10, 60]
    assert j.dtype == np.int64


def test_cell_index_of_a_scalar_and_a_list():
    assert int(cell_index(37.5, 0.0, 15.0)) == 2       # floor(2.5)
    assert cell_index([0.0, -0.001], 0.0, 15.0).tolist() == [0, -1]


# ---------------------------------------------------------------- interp_weights
def test_interp_weights_centre_convention():
    # offset 0.5, origin 0, dx 10, 4 cells: the values sit at the centres 5, 15, 25, 35
    x = np.array([5.0, 15.0, 10.0, 12.5, 0.0, -20.0, 35.0, 40.0, 400.0])
    j, lam = interp_weights(x, 0.0, DX, 4)
    # u = x / 10 - 0.5:
    #   5 -> 0 (centre of cell 0): j 0, lam 0
    #  15 -> 1 (centre of cell 1): j 1, lam 0
    #  10 -> 0.5 (boundary 0|1): j 0, lam 0.5 (mean of the two)
    #  12.5 -> 0.75: j 0, lam 0.75
    #   0 -> -0.5, -20 -> -2.5 (before the first centre): j 0, lam clipped to 0
    #  35 -> 3 (last centre): j clipped to n - 2 = 2, lam = 3 - 2 = 1
    #  40 -> 3.5, 400 -> 39.5 (beyond): j 2, lam clipped to 1
    assert j.tolist() == [0, 1, 0, 0, 0, 0, 2, 2, 2]
    np.testing.assert_allclose(lam, [0.0, 0.0, 0.5, 0.75, 0.0, 0.0, 1.0, 1.0, 1.0], atol=1e-12)


def test_interp_weights_upstream_edge_convention():
    # offset 0.0 (the paper's lambda = d/dx - j): the values sit on the upstream edges 0, 10, 20, 30
    x = np.array([10.0, 5.0, 12.5, 0.0, 30.0, 45.0])
    j, lam = interp_weights(x, 0.0, DX, 4, offset=0.0)
    # u = x / 10: 10 -> 1 (j 1, lam 0); 5 -> 0.5 (j 0, lam 0.5); 12.5 -> 1.25 (j 1, lam 0.25);
    # 0 -> 0 (j 0, lam 0); 30 -> 3 (j 2, lam 1); 45 -> 4.5 (j 2, lam 1)
    assert j.tolist() == [1, 0, 1, 0, 2, 2]
    np.testing.assert_allclose(lam, [0.0, 0.5, 0.25, 0.0, 1.0, 1.0], atol=1e-12)


def test_the_two_conventions_differ_by_half_a_cell():
    # the same position 12.5 m: centre convention j 0, lam 0.75; edge convention j 1, lam 0.25
    j_c, lam_c = interp_weights(12.5, 0.0, DX, 4)
    j_e, lam_e = interp_weights(12.5, 0.0, DX, 4, offset=0.0)
    assert (int(j_c), float(lam_c)) == (0, pytest.approx(0.75))
    assert (int(j_e), float(lam_e)) == (1, pytest.approx(0.25))


def test_interp_weights_with_an_origin_and_two_cells():
    # origin 1000, dx 15, 2 cells (centres 1007.5, 1022.5): j is always 0
    j, lam = interp_weights([1000.0, 1015.0, 1020.0, 1100.0], 1000.0, 15.0, 2)
    # u = (x - 1000) / 15 - 0.5: -0.5 -> lam 0; 0.5 -> 0.5; 0.8333 -> 0.8333; 6.1667 -> 1
    assert j.tolist() == [0, 0, 0, 0]
    np.testing.assert_allclose(lam, [0.0, 0.5, 12.5 / 15.0, 1.0], atol=1e-12)


@pytest.mark.parametrize("n_cells", [1, 0, -3])
def test_interp_weights_needs_two_cells(n_cells):
    with pytest.raises(ValueError, match="at least two cells"):
        interp_weights([5.0], 0.0, DX, n_cells)


# ---------------------------------------------------------------- interp_field
FIELD = np.array([[10.0, 20.0, 30.0, 40.0],
                  [1.0, 2.0, 3.0, 4.0]])


def test_interp_field_hand_values():
    lanes = [0, 1, 0, 1, 1]
    x = [12.5, 10.0, 40.0, 5.0, -3.0]
    got = interp_field(FIELD, lanes, x, 0.0, DX)
    # lane 0 at 12.5: j 0, lam 0.75 -> 0.25 * 10 + 0.75 * 20 = 17.5
    # lane 1 at 10 (boundary): 0.5 * 1 + 0.5 * 2 = 1.5
    # lane 0 at 40 (beyond the last centre): 40
    # lane 1 at 5 (centre of cell 0): 1; at -3 (before it): 1
    np.testing.assert_allclose(got, [17.5, 1.5, 40.0, 1.0, 1.0], atol=1e-12)


def test_interp_field_edge_convention_and_origin():
    # offset 0, origin 100: position 112.5 -> u 1.25, j 1, lam 0.25
    # lane 0: 0.75 * 20 + 0.25 * 30 = 22.5; lane 1: 0.75 * 2 + 0.25 * 3 = 2.25
    got = interp_field(FIELD, [0, 1], [112.5, 112.5], 100.0, DX, offset=0.0)
    np.testing.assert_allclose(got, [22.5, 2.25], atol=1e-12)


def test_interp_field_is_exact_for_a_linear_field_between_the_centres():
    # f = 2 x_centre + 1 at centres 5, 15, 25, 35 -> 11, 31, 51, 71; at 7, 21.3, 33: 2 x + 1
    field = np.array([[11.0, 31.0, 51.0, 71.0]])
    x = np.array([7.0, 21.3, 33.0])
    np.testing.assert_allclose(interp_field(field, np.zeros(3, dtype=int), x, 0.0, DX),
                               2.0 * x + 1.0, atol=1e-12)


def test_a_cell_grid_covers_its_length_with_whole_cells():
    g = CellGrid.covering(2, 850.0, 15.0)            # 56.67 cells: the 57th reaches past the end
    assert (g.n_lanes, g.n_cells, g.cell_length_m, g.origin_m, g.end_m) == (2, 57, 15.0, 0.0, 855.0)
    assert CellGrid.covering(3, 150.0, 15.0, origin_m=10.0) == CellGrid(3, 10, 15.0, 10.0)   # exact: no 11th
    assert CellGrid.covering(1, 6.9, 0.3).n_cells == 23      # 6.9 / 0.3 = 23.000000000000004: rounding, no 24th


def test_the_estimator_refuses_a_grid_of_another_cell_length():
    from ecolc_estimator.estimator_core import EstimatorCore

    with pytest.raises(ValueError, match="cell model"):
        EstimatorCore(CellGrid.covering(2, 150.0, 10.0))
