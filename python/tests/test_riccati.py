"""care / dare: residuals checked in NumPy, against SciPy when it is installed."""
import numpy as np
import pytest

import kestrel


def random_problem(seed, n=5, m=2):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    F = rng.standard_normal((n, n))
    Q = F @ F.T + np.eye(n)
    G = rng.standard_normal((m, m))
    R = G @ G.T + np.eye(m)
    return A, B, Q, R


def test_care_solution_has_the_certified_residual_and_stabilizes():
    A, B, Q, R = random_problem(11)
    r = kestrel.care(A, B, Q, R)
    assert r.status == "ok", r.message
    X, K = r.X, r.K
    residual = A.T @ X + X @ A - X @ B @ np.linalg.solve(R, B.T @ X) + Q
    scale = np.linalg.norm(Q) + 2 * np.linalg.norm(A) * np.linalg.norm(X) + \
        np.linalg.norm(X) ** 2 * np.linalg.norm(B @ np.linalg.solve(R, B.T))
    assert np.linalg.norm(residual) / scale < 1e-13
    assert r.relative_residual < 1e-13 and r.forward_error_bound < 1e-10 and r.rcond > 0
    assert np.allclose(K, np.linalg.solve(R, B.T @ X), rtol=1e-12, atol=1e-12)
    margin = -np.max(np.linalg.eigvals(A - B @ K).real)
    assert margin > 0 and np.isclose(r.closed_loop_margin, margin, rtol=1e-8)
    assert np.allclose(X, X.T) and np.min(np.linalg.eigvalsh(X)) > 0


def test_care_and_dare_agree_with_scipy():
    linalg = pytest.importorskip("scipy.linalg")
    A, B, Q, R = random_problem(5)
    X = kestrel.care(A, B, Q, R).X
    Xs = linalg.solve_continuous_are(A, B, Q, R)
    assert np.linalg.norm(X - Xs) <= 1e-9 * np.linalg.norm(Xs)
    Ad = A / (1.1 * np.max(np.abs(np.linalg.eigvals(A))))
    Xd = kestrel.dare(Ad, B, Q, R).X
    Xds = linalg.solve_discrete_are(Ad, B, Q, R)
    assert np.linalg.norm(Xd - Xds) <= 1e-9 * np.linalg.norm(Xds)


def test_dare_residual_and_gain():
    A, B, Q, R = random_problem(23, n=4, m=1)
    r = kestrel.dare(A, B, Q, R, method="schur")
    assert r.status == "ok", r.message
    X, K = r.X, r.K
    BXB = R + B.T @ X @ B
    residual = A.T @ X @ A - X - A.T @ X @ B @ np.linalg.solve(BXB, B.T @ X @ A) + Q
    assert np.linalg.norm(residual) / np.linalg.norm(X) < 1e-12
    assert np.allclose(K, np.linalg.solve(BXB, B.T @ X @ A), rtol=1e-11, atol=1e-12)
    assert np.max(np.abs(np.linalg.eigvals(A - B @ K))) < 1 and r.method.startswith("schur")


def test_care_default_r_is_the_identity_like_python_control():
    A, B, Q, _ = random_problem(2)
    assert np.allclose(kestrel.care(A, B, Q).X, kestrel.care(A, B, Q, np.eye(2)).X, rtol=1e-14)


def test_no_stabilizing_solution_is_a_status_not_an_exception():
    # x' = x + 0 u: the unstable mode cannot be moved by u.
    r = kestrel.care([[1.0]], [[0.0]], [[1.0]], [[1.0]])
    assert r.status != "ok" and r.message


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(Q=[[1.0, 2.0], [0.0, 1.0]]), "Q.*symmetric"),
        (dict(B=np.ones((3, 1))), "B: expected 2 x"),
        (dict(R=[[np.nan]]), "R.*NaN"),
    ],
)
def test_bad_problems_raise_value_error_naming_the_matrix(kwargs, message):
    problem = dict(A=[[0.0, 1.0], [0.0, 0.0]], B=[[0.0], [1.0]], Q=np.eye(2), R=[[1.0]])
    problem.update(kwargs)
    with pytest.raises(ValueError, match=message):
        kestrel.care(**problem)


def test_unknown_method_is_a_value_error():
    with pytest.raises(ValueError, match="method|riccati"):
        kestrel.care(np.eye(1) * -1, [[1.0]], [[1.0]], method="magic")
