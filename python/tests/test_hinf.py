"""hinfnorm of systems with known norms; hinfsyn checked by an independent closed loop."""
import pathlib

import numpy as np
import pytest

import kestrel
from conftest import numpy_freqresp, numpy_lft, sweep_peak


def test_first_order_lag_has_norm_one_at_dc():
    r = kestrel.hinfnorm(kestrel.tf2ss([1.0], [1.0, 1.0]))
    assert r.status == "ok"
    assert abs(r.norm - 1.0) < 1e-9 and r.peak_frequency == 0.0
    assert r.lower_bound <= 1.0 + 1e-12 <= r.upper_bound + 2e-12


@pytest.mark.parametrize("zeta", [0.05, 0.2])
def test_lightly_damped_second_order_peak(zeta):
    wn = 3.0
    r = kestrel.hinfnorm(kestrel.tf2ss([wn**2], [1.0, 2 * zeta * wn, wn**2]))
    peak = 1.0 / (2 * zeta * np.sqrt(1 - zeta**2))
    assert r.status == "ok"
    assert abs(r.norm - peak) <= 1e-8 * peak
    assert abs(r.peak_frequency - wn * np.sqrt(1 - 2 * zeta**2)) < 1e-4 * wn
    assert r.iterations == len(r.log) >= 1


def test_unstable_system_has_infinite_norm_and_a_finite_l_inf_norm():
    sys = kestrel.tf2ss([1.0], [1.0, -1.0])  # 1/(s - 1): |G(jw)| <= 1, attained at w = 0
    r = kestrel.hinfnorm(sys)
    assert r.status == "unstable" and np.isinf(r.norm)
    assert abs(kestrel.hinfnorm(sys, allow_unstable=True).norm - 1.0) < 1e-9


def test_hinfnorm_rejects_a_bad_tolerance():
    with pytest.raises(ValueError, match="relative_tolerance|rel"):
        kestrel.hinfnorm(kestrel.tf2ss([1.0], [1.0, 1.0]), rel_tol=2.0)


def mixed_sensitivity_plant():
    """G = 10/((s + 1)(0.2 s + 1)), W1 = performance_weight, W2 = 0.1: python-control's
    augw(G, w1, w2) shape, outputs [z1; z2; e], inputs [w; u]. (A pole of G on the axis would
    be a zero of P21 there: refused by the assumptions.)"""
    G = kestrel.tf2ss([10.0], [0.2, 1.2, 1.0])
    W1 = kestrel.performance_weight(ms=2.0, wb=0.5, a=1e-3).model
    W2 = kestrel.StateSpace.gain([[0.1]])
    return kestrel.augw(G, W1, W2)


def test_hinfsyn_controller_stabilizes_and_meets_gamma_independently():
    # 1 % above gamma_opt: the controller at gamma_opt itself has a pole near -2e6 and a
    # closed-loop A with cond 5e15, on which NumPy's dense solves lose 6 digits.
    P = mixed_sensitivity_plant()
    result = kestrel.hinfsyn(P, 1, 1, suboptimal=0.01)
    assert result.status == "ok", result.message
    K, CL, gamma = result  # python-control's unpacking
    assert gamma == result.gamma and np.isclose(gamma, 1.01 * result.gamma_opt, rtol=1e-12)
    Acl, Bcl, Ccl, Dcl = numpy_lft(P, K, 1, 1)
    assert np.max(np.linalg.eigvals(Acl).real) < 0  # stabilizing, u = K y
    peak = sweep_peak(Acl, Bcl, Ccl, Dcl)
    assert peak <= gamma * (1 + 1e-6)
    assert peak >= 0.999 * result.closed_loop_hinf  # the sweep finds the certified norm
    # CL is the same closed loop as NumPy's.
    w = np.array([0.0, 0.3, 2.0, 40.0])
    assert np.allclose(kestrel.freqresp(CL, w).response, numpy_freqresp(Acl, Bcl, Ccl, Dcl, w),
                       rtol=1e-9, atol=1e-12)
    assert all(check.holds for check in result.assumptions)
    assert result.log and result.log[-1].gamma > 0 and result.mode == "output_feedback"


def test_hinfsyn_below_the_optimum_is_infeasible_as_a_status():
    P = mixed_sensitivity_plant()
    gamma_opt = kestrel.hinfsyn(P, 1, 1).gamma_opt
    r = kestrel.hinfsyn(P, 1, 1, gamma_max=0.9 * gamma_opt)
    assert r.status == "infeasible" and r.controller is None and r.closed_loop is None
    K, CL, gamma = r
    assert K is None and CL is None and r.message


def test_hinfsyn_bad_partition_is_a_value_error():
    P = mixed_sensitivity_plant()
    with pytest.raises(ValueError, match="nmeas|ncon"):
        kestrel.hinfsyn(P, 5, 1)
    with pytest.raises(ValueError, match="regularize"):
        kestrel.hinfsyn(P, 1, 1, regularize="sometimes")


def test_augw_needs_w1_and_rejects_an_unstable_weight():
    G = kestrel.tf2ss([1.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="w1"):
        kestrel.augw(G)
    with pytest.raises(ValueError, match="W1|unstable|pole"):
        kestrel.augw(G, kestrel.tf2ss([1.0], [1.0, -1.0]))


def test_hinfsyn_on_compleib_ac4_reaches_the_published_optimum():
    # COMPleib AC4 (bundled data/compleib): the verified full-order optimum 0.557291 that
    # `kestrel bench hinfsyn` compares against (docs/hinf-compleib.md).
    path = pathlib.Path(__file__).resolve().parents[2] / "data" / "compleib" / "AC4.json"
    plant = kestrel.read_model(str(path))
    assert plant.format == "compleib" and (plant.nmeas, plant.ncon) == (2, 1)
    result = kestrel.hinfsyn(plant.model, plant.nmeas, plant.ncon)
    assert result.status == "ok", result.message
    assert abs(result.gamma_opt / 0.557291 - 1.0) < 1e-5
    K, CL, gamma = result
    Acl, Bcl, Ccl, Dcl = numpy_lft(plant.model, K, plant.nmeas, plant.ncon)
    assert np.max(np.linalg.eigvals(Acl).real) < 0
    assert sweep_peak(Acl, Bcl, Ccl, Dcl) <= gamma * (1 + 1e-6)
