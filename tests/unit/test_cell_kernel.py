"""The compiled cell-model kernel (ecolc_model.cell_kernel) is bit-identical to the numpy
formulation it replaced (tests/helpers/cell_model_reference.py), on every branch: red
light (at the first cell too), given boundaries, lane changes, unclipped sigma points,
batches, the flux limiter off, and states beyond the bounds."""

import dataclasses

import numpy as np
import pytest

from ecolc_model import cell_model as cm
from ecolc_model.params import CellModelParams
from helpers.cell_model_reference import reference_step

P = CellModelParams()


def _state(rng, shape, spread=1.0):
    rho = rng.uniform(-0.02 * spread, 0.13 * (1.0 + 0.2 * spread), shape)
    v = rng.uniform(-1.0 * spread, 15.0 + 2.0 * spread, shape)
    rho[..., rng.integers(0, shape[-1], 3)] = 0.0          # empty cells
    rho[..., rng.integers(0, shape[-1], 2)] = P.rho_jam_veh_per_m   # jammed cells
    return rho, v


def _assert_same(got, want):
    for g, w in zip(got, want):
        assert g.shape == w.shape
        # equal values, -0.0 == 0.0 (zeros may differ in sign only), NaN where both have NaN
        # (unclipped infinite densities overflow in both)
        assert np.array_equal(g, w, equal_nan=True), float(np.nanmax(np.abs(g - w)))


CASES = {
    "plain": {},
    "red": {"signal": cm.SignalTiming(40, ((0.2, 30.0),))},
    "red_first_cell": {"signal": cm.SignalTiming(0, ((-1.0, 30.0),))},
    "red_last_cell": {"signal": cm.SignalTiming(56, ((0.6, 30.0),))},
    "turns_red_mid_step": {"signal": cm.SignalTiming(30, ((0.7, 30.0),)), "t_s": 0.0},
    "boundaries": {"inflow_rho": 0.04, "inflow_v": 11.0, "outflow_rho": 0.12},
    "boundaries_per_lane": {"inflow_rho": np.array([0.01, 0.05]), "inflow_v": np.array([14.0, 3.0]),
                            "outflow_rho": np.array([0.0, 0.13])},
    "n_substeps": {"n_substeps": 5},
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("clip", [True, False])
@pytest.mark.parametrize("lc", [False, True])
def test_kernel_is_bit_identical_to_the_numpy_formulation(case, clip, lc):
    rng = np.random.default_rng(abs(hash((case, clip, lc))) % 2**32)
    kw = dict(CASES[case])
    for shape in ((2, 57), (7, 2, 57)):
        if kw.get("inflow_rho") is not None and np.ndim(kw["inflow_rho"]) and shape[0] != 2:
            continue
        rho, v = _state(rng, shape)
        if lc:
            rho_lc = np.zeros(shape)
            rho_lc[..., 0, 10] = 1.0 / 15.0
            rho_lc[..., 1, 10] = -1.0 / 15.0
            rho_lc[..., 1, 33] = 0.5 / 15.0
            rho_lc[..., 0, 33] = -0.5 / 15.0
            v_lc = np.where(rho_lc != 0.0, rng.uniform(0.0, 15.0, shape), 0.0)
            kw.update(rho_lc=rho_lc, v_lc=v_lc)
        for dt in (0.5, 1.0, 2.3):
            got = cm.step(rho, v, dt, P, clip=clip, **kw)
            want = reference_step(rho, v, dt, P, clip=clip, **kw)
            _assert_same(got, want)
            rho, v = got


def test_kernel_without_flux_limiter_and_over_a_rollout():
    p = dataclasses.replace(P, flux_limiter=False)
    rng = np.random.default_rng(5)
    rho, v = _state(rng, (3, 40), spread=0.0)
    sig = cm.SignalTiming(25, ((3.0, 9.0),))
    r1, v1 = rho, v
    r2, v2 = rho, v
    for k in range(10):
        r1, v1 = cm.step(r1, v1, 1.0, p, signal=sig, t_s=float(k))
        r2, v2 = reference_step(r2, v2, 1.0, p, signal=sig, t_s=float(k))
        _assert_same((r1, v1), (r2, v2))


def test_equilibrium_speed_is_the_kernels_on_a_homogeneous_road():
    """A homogeneous state with zero-gradient boundaries has no flux, convection or
    pressure terms, so one sub-step is pure relaxation towards eq. (eqVe):
    V' = V_e h / tau + V (1 - h / tau), with V_e from ``equilibrium_speed_mps``."""
    for rho0 in (0.0, 0.03, 0.08, 0.125):
        rho = np.full((1, 5), rho0)
        v = np.full((1, 5), 9.0)
        h = 0.5
        _, v1 = cm.step(rho, v, h, P, n_substeps=1)
        ve = cm.equilibrium_speed_mps(rho, P)
        np.testing.assert_array_equal(v1, ve * (h / P.tau_s) + v * (1.0 - h / P.tau_s))


@pytest.mark.parametrize("clip", [True, False])
@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the reference overflows on inf, as it did
def test_kernel_makes_non_finite_inputs_valid_as_the_numpy_formulation(clip):
    rng = np.random.default_rng(9)
    rho, v = _state(rng, (2, 30))
    rho[0, 3], rho[1, 7], rho[1, 8] = np.nan, np.inf, -np.inf
    v[0, 5], v[1, 2], v[0, 9] = np.nan, np.inf, -np.inf
    _assert_same(cm.step(rho, v, 1.0, P, clip=clip), reference_step(rho, v, 1.0, P, clip=clip))
