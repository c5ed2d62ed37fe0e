"""W2 makeweight / performance_weight and the certified W1 fit, checked by NumPy sweeps."""
import numpy as np
import pytest

import kestrel
from conftest import numpy_freqresp


def magnitude(sys, w):
    return np.abs(numpy_freqresp(sys.A, sys.B, sys.C, sys.D, w)[0, 0])


def test_makeweight_meets_its_three_gains():
    W = kestrel.makeweight(dc=100.0, crossover=10.0, magnitude=1.0, hf=0.5, order=2)
    assert (W.dc_gain, W.hf_gain, W.crossover_frequency, W.order) == (100.0, 0.5, 10.0, 2)
    assert np.allclose(magnitude(W.model, [0.0, 10.0, 1e7]), [100.0, 1.0, 0.5], rtol=1e-6)
    assert np.all(np.linalg.eigvals(W.model.A).real < 0)
    w = np.logspace(-2, 4, 200)  # monotonic from dc to hf, as the closed form
    assert np.all(np.diff(magnitude(W.model, w)) < 0)
    assert np.allclose(magnitude(W.model, w), [W.magnitude(x) for x in w], rtol=1e-10)


def test_performance_weight_is_the_seed_form():
    W = kestrel.performance_weight(ms=1.5, wb=50.24, a=0.01)
    w = np.array([0.0, 3.0, 1e8])
    expected = np.abs((1j * w / 1.5 + 50.24) / (1j * w + 50.24 * 0.01))
    assert np.allclose(magnitude(W.model, w), expected, rtol=1e-7)


def test_makeweight_rejects_a_crossover_outside_the_gains():
    with pytest.raises(ValueError, match="magnitude|crossover"):
        kestrel.makeweight(dc=10.0, crossover=1.0, magnitude=20.0, hf=0.1)


def radius_on(w):
    """A radius rising from 0.05 to 5 with a bump near 30 rad/s."""
    s = 1j * w
    return np.abs(0.05 * (s + 1.0) / (s / 100.0 + 1.0)) * (1.0 + 0.5 * np.exp(-np.log(w / 30.0) ** 2))


def test_w1_fit_is_certified_and_over_bounds_the_step_envelope_between_grid_points():
    w = np.logspace(-1, 3, 40)
    r = radius_on(w)
    fit = kestrel.fit_w1(w, r, order=2)
    assert fit.status == "success" and fit.certified and fit.order == 2
    assert fit.weight.n == 2 and np.all(fit.poles.real < 0) and np.all(fit.zeros.real < 0)
    # Independent: |W1| against max(r_k, r_k+1) on a fine grid inside every interval.
    for k in range(len(w) - 1):
        inside = np.linspace(w[k], w[k + 1], 25)
        assert np.min(magnitude(fit.weight, inside)) >= max(r[k], r[k + 1]) * (1 - 1e-9)
    excess = 20 * np.log10(magnitude(fit.weight, w) / r)
    assert np.isclose(np.max(excess), fit.max_excess_db, atol=1e-6)
    assert fit.orders and fit.orders[-1].certified


def test_certify_weight_refuses_a_weight_that_dips_below_the_radius():
    w = np.logspace(-1, 3, 40)
    r = radius_on(w)
    low = kestrel.StateSpace.gain([[np.median(r)]])
    cert = kestrel.certify_weight(low, w, r)
    assert not cert.certified and cert.failed_intervals > 0
    assert cert.min_margin_db < 0
    high = kestrel.StateSpace.gain([[2 * np.max(r)]])
    assert kestrel.certify_weight(high, w, r).certified


def test_fit_w1_rejects_a_negative_radius():
    w = np.logspace(0, 2, 10)
    r = np.ones(10)
    r[3] = -1.0
    with pytest.raises(ValueError, match="radius"):
        kestrel.fit_w1(w, r)
    with pytest.raises(ValueError, match="optimizer"):
        kestrel.fit_w1(w, np.ones(10), optimizer="simplex")


def nominal_and_measurements(w):
    """G = 1/(s + 1) and three 'measurements' G (1 + d_i e^{j phi_i}) with known deviations."""
    G = kestrel.tf2ss([1.0], [1.0, 1.0])
    g = numpy_freqresp(G.A, G.B, G.C, G.D, w)[0, 0]
    deviations = [0.1 * np.exp(0.3j), 0.2 * np.exp(-1.0j), 0.05 * np.exp(2.0j)]
    data = [kestrel.FrequencyResponse(w, g * (1.0 + d) * (1.0 + 0.5 * w / (w + 10.0)))
            for d in deviations]
    expected = np.max([np.abs(g * (1.0 + d) * (1.0 + 0.5 * w / (w + 10.0)) - g)
                       for d in deviations], axis=0)
    return G, data, expected


def test_uncertainty_radius_of_measurements_about_a_model_feeds_the_w1_fit():
    w = np.logspace(-1, 2, 30)
    G, data, expected = nominal_and_measurements(w)
    radius = kestrel.uncertainty_radius(data, G)
    assert radius.status == "ok" and np.array_equal(radius.frequencies, w)
    assert np.allclose(radius.radius, expected, rtol=1e-12)
    fit = kestrel.fit_w1(radius.frequencies, radius.radius, order=1)
    assert fit.certified
    assert np.all(magnitude(fit.weight, w) >= expected * (1 - 1e-9))


def test_read_frf_reads_an_instrument_csv(tmp_path):
    f_hz = np.logspace(-1, 2, 20)
    w = 2 * np.pi * f_hz
    h = 1.0 / (1j * w / 5.0 + 1.0)
    rows = [f"{f!r},{20 * np.log10(abs(x))!r},{np.degrees(np.angle(x))!r}" for f, x in zip(f_hz, h)]
    path = tmp_path / "frf.csv"
    path.write_text("Frequency (Hz),Magnitude (dB),Phase (deg)\n" + "\n".join(rows) + "\n")
    (data,) = kestrel.read_frf(str(path))
    assert np.allclose(data.frequencies, w, rtol=1e-14)
    assert np.allclose(data.response[0, 0], h, rtol=1e-12)


def test_frequency_response_data_rejects_a_grid_mismatch():
    with pytest.raises(ValueError, match="response: expected 3 frequencies"):
        kestrel.FrequencyResponse([1.0, 2.0, 3.0], np.ones((1, 1, 2)))
    with pytest.raises(ValueError, match="form"):
        kestrel.uncertainty_radius([kestrel.FrequencyResponse([1.0], [1.0])], None, form="relative")
