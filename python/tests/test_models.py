"""StateSpace, model files and freqresp against NumPy."""
import json

import numpy as np
import pytest

import kestrel
from conftest import numpy_freqresp

A = [[0.0, 1.0], [-2.0, -0.3]]
B = [[0.0], [1.0]]
C = [[1.0, 0.0]]


def test_state_space_keeps_the_matrices_and_the_json_field_names():
    sys = kestrel.StateSpace(A, B, C, 0, inputs=["force"], outputs=["position"])
    assert np.array_equal(sys.A, A) and np.array_equal(sys.B, B) and np.array_equal(sys.C, C)
    assert sys.D.shape == (1, 1) and sys.D[0, 0] == 0.0  # scalar 0: the p x m zero matrix
    assert (sys.n, sys.m, sys.p, sys.Ts) == (2, 1, 1, 0.0)
    assert (sys.nstates, sys.ninputs, sys.noutputs, sys.dt) == (2, 1, 1, 0.0)
    assert sys.inputs == ["force"] and sys.outputs == ["position"]
    assert not sys.isdtime()
    assert np.allclose(sorted(sys.poles(), key=lambda z: z.imag),
                       sorted(np.linalg.eigvals(A), key=lambda z: z.imag))


def test_model_file_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(7)
    a, b = rng.standard_normal((3, 3)), rng.standard_normal((3, 2))
    c, d = rng.standard_normal((2, 3)) / 3.0, rng.standard_normal((2, 2)) * 1e-17
    sys = kestrel.StateSpace(a, b, c, d, 0.01)
    path = tmp_path / "plant.json"
    kestrel.write_model(str(path), sys, ncon=1, nmeas=1)
    document = json.loads(path.read_text())
    assert document["n"] == 3 and document["Ts"] == 0.01 and document["ncon"] == 1
    back = kestrel.read_model(str(path))
    assert back.format == "kestrel" and (back.ncon, back.nmeas) == (1, 1)
    for name in "ABCD":  # shortest round-trip numbers: bit for bit
        assert np.array_equal(getattr(back.model, name), getattr(sys, name))
    assert back.model.Ts == 0.01
    assert kestrel.model_from_json(kestrel.model_json(sys)).ncon is None


def test_write_model_rejects_a_bad_partition_and_writes_nothing(tmp_path):
    sys = kestrel.StateSpace(A, B, C, [[0.0]])
    path = tmp_path / "plant.json"
    with pytest.raises(ValueError, match="ncon: expected at most m = 1, got 2"):
        kestrel.write_model(str(path), sys, ncon=2, nmeas=1)
    with pytest.raises(ValueError, match="nmeas: missing"):
        kestrel.write_model(str(path), sys, ncon=1)
    assert not path.exists()


def test_read_model_names_the_file_and_the_field(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"A": [[1, 2]], "B": [[1]], "C": [[1]], "D": [[0]]}')
    with pytest.raises(ValueError, match="bad.json.*A"):
        kestrel.read_model(str(path))


@pytest.mark.parametrize(
    "args, message",
    [
        ((A, [[0.0, 1.0]], C, [[0.0]]), r"B: expected 2 x \d+, got 1 x 2"),
        ((A, B, [[1.0, 0.0, 0.0]], [[0.0]]), "C: expected"),
        (([[0.0, np.nan], [1.0, 0.0]], B, C, [[0.0]]), "A.*NaN"),
        ((A, B, C, [[np.inf]]), "D.*[Ii]nf"),
        ((A, np.ones((2, 1, 1)), C, [[0.0]]), "B: expected a 2-D array, got 3 dimensions"),
        ((A, B, C, [[1j]]), "D: expected real numbers, got a complex array"),
        ((A, B, C, [["x"]]), "D: expected an array of real numbers"),
    ],
)
def test_bad_matrices_raise_value_error_naming_the_matrix(args, message):
    with pytest.raises(ValueError, match=message):
        kestrel.StateSpace(*args)


def test_negative_sample_time_is_rejected():
    with pytest.raises(ValueError, match="Ts|sample time"):
        kestrel.StateSpace(A, B, C, 0, -1.0)


def test_freqresp_matches_numpy_solve_continuous_and_discrete():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((4, 4)) - 3.0 * np.eye(4)
    b, c, d = rng.standard_normal((4, 2)), rng.standard_normal((3, 4)), rng.standard_normal((3, 2))
    w = np.logspace(-2, 2, 50)
    for Ts in (0.0, 0.05):
        sys = kestrel.StateSpace(a if Ts == 0 else a * Ts + np.eye(4), b, c, d, Ts)
        w_grid = w if Ts == 0 else w[w < np.pi / Ts]
        response = kestrel.freqresp(sys, w_grid)
        assert response.response.shape == (3, 2, len(w_grid))
        assert np.array_equal(response.frequencies, w_grid)
        expected = numpy_freqresp(sys.A, b, c, d, w_grid, Ts)
        assert np.max(np.abs(response.response - expected)) <= 1e-12 * np.max(np.abs(expected))
        assert not any(response.near_pole)


def test_freqresp_rejects_a_decreasing_grid():
    sys = kestrel.StateSpace(A, B, C, 0)
    with pytest.raises(ValueError, match="not strictly increasing at index 1"):
        kestrel.freqresp(sys, [1.0, 0.5])


def test_tf2ss_realizes_the_transfer_function():
    sys = kestrel.tf2ss([1.0, 3.0], [1.0, 2.0, 5.0])
    w = np.array([0.0, 0.7, 3.0])
    expected = (1j * w + 3.0) / ((1j * w) ** 2 + 2.0 * (1j * w) + 5.0)
    assert np.allclose(kestrel.freqresp(sys, w).response[0, 0], expected, rtol=1e-13)
    with pytest.raises(ValueError):
        kestrel.tf2ss([1.0, 0.0, 0.0, 0.0], [1.0, 1.0])  # improper


def test_c2d_zoh_matches_the_matrix_exponential():
    sys = kestrel.StateSpace([[-1.0]], [[1.0]], [[1.0]], 0)
    d = kestrel.c2d(sys, 0.1)
    assert d.Ts == 0.1 and np.isclose(d.A[0, 0], np.exp(-0.1), rtol=1e-14)
    assert np.isclose(d.B[0, 0], 1.0 - np.exp(-0.1), rtol=1e-13)
