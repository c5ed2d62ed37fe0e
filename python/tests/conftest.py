"""Independent NumPy references for the kestrel module's tests (nothing here calls kestrel)."""
import numpy as np


def numpy_freqresp(A, B, C, D, w, Ts=0.0):
    """C (sI - A)^-1 B + D at s = jw (or e^{jw Ts}) by dense solves: p x m x nw."""
    A, B, C, D = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (A, B, C, D))
    n = A.shape[0]
    out = np.empty((C.shape[0], B.shape[1], len(w)), dtype=complex)
    for k, wk in enumerate(w):
        s = np.exp(1j * wk * Ts) if Ts > 0 else 1j * wk
        out[:, :, k] = C @ np.linalg.solve(s * np.eye(n) - A, B) + D if n else D
    return out


def numpy_lft(P, K, nmeas, ncon):
    """Lower LFT F_l(P, K) with u = K y, formed from the state-space data (D22 = 0 assumed,
    as for every plant these tests build): returns (A, B, C, D) of w -> z."""
    A, B, C, D = P.A, P.B, P.C, P.D
    nw, nz = B.shape[1] - ncon, C.shape[0] - nmeas
    assert np.allclose(D[nz:, nw:], 0.0)
    B1, B2 = B[:, :nw], B[:, nw:]
    C1, C2 = C[:nz, :], C[nz:, :]
    D11, D12, D21 = D[:nz, :nw], D[:nz, nw:], D[nz:, :nw]
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    Acl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
    Bcl = np.vstack([B1 + B2 @ Dk @ D21, Bk @ D21])
    Ccl = np.hstack([C1 + D12 @ Dk @ C2, D12 @ Ck])
    Dcl = D11 + D12 @ Dk @ D21
    return Acl, Bcl, Ccl, Dcl


def sweep_peak(A, B, C, D, w_min=1e-3, w_max=1e3, points=4000):
    """max sigma_max(G(jw)) over a log grid, refined around the best point: a lower bound of
    the H-inf norm computed without kestrel."""
    def peak_on(w):
        H = numpy_freqresp(A, B, C, D, w)
        sigma = [np.linalg.norm(H[:, :, k], 2) for k in range(len(w))]
        k = int(np.argmax(sigma))
        return sigma[k], k

    w = np.concatenate([[0.0], np.logspace(np.log10(w_min), np.log10(w_max), points)])
    best, k = peak_on(w)
    lo, hi = w[max(k - 1, 0)], w[min(k + 1, len(w) - 1)]
    fine, _ = peak_on(np.linspace(lo, hi, 400))
    return max(best, fine)
