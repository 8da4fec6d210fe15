"""UKF bank: filterpy parity, square-root conventions, robustness safeguards."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from ssa_marl.estimation import SigmaWeights, UKFBank, psd_square_root
from ssa_marl.physics import elements_to_state, propagate

P0_CH3 = np.diag([10.0, 10.0, 10.0, 0.1, 0.1, 0.1])  # Table 3.1
Q_CH3 = np.diag([1e-3] * 3 + [1e-5] * 3)
R_CH5 = np.diag([0.1] * 3 + [0.01] * 3)  # Table 5.8


def leo_catalogue(rng: np.random.Generator, count: int) -> np.ndarray:
    return elements_to_state(
        rng.uniform(6778.0, 7178.0, count),
        0.0,
        rng.uniform(0.0, np.pi / 2, count),
        rng.uniform(0.0, 2 * np.pi, count),
        0.0,
        rng.uniform(0.0, 2 * np.pi, count),
    )


def assert_psd(P: np.ndarray) -> None:
    assert np.isfinite(P).all()
    np.testing.assert_array_equal(P, np.swapaxes(P, -1, -2))
    w = np.linalg.eigvalsh(P)
    assert (w[:, 0] >= -1e-9 * np.abs(w).max(axis=1)).all()


@pytest.mark.parametrize(
    ("alpha", "kappa", "x_rtol", "p_rtol"), [(1.0, 0.0, 1e-9, 1e-9), (1e-3, -3.0, 1e-8, 1e-6)]
)
def test_matches_filterpy_over_50_cycles(alpha, kappa, x_rtol, p_rtol):
    rng = np.random.default_rng(5)
    count = 6
    truth = leo_catalogue(rng, count)
    x0 = truth + rng.standard_normal((count, 6)) * np.sqrt(np.diag(P0_CH3))
    bank = UKFBank(x0, np.repeat(P0_CH3[None], count, 0), Q_CH3, alpha=alpha, beta=2.0, kappa=kappa)
    filters = []
    for i in range(count):
        f = UnscentedKalmanFilter(
            6,
            6,
            100.0,
            hx=lambda x: x,
            fx=propagate,
            points=MerweScaledSigmaPoints(6, alpha, 2.0, kappa),
        )
        f.x, f.P, f.Q, f.R = x0[i].copy(), P0_CH3.copy(), Q_CH3.copy(), R_CH5.copy()
        filters.append(f)
    for _ in range(50):
        bank.predict(100.0)
        for f in filters:
            f.predict()
        truth = propagate(truth, 100.0)
        z = truth + rng.standard_normal((count, 6)) * np.sqrt(np.diag(R_CH5))
        measured = np.flatnonzero(rng.uniform(size=count) < 0.5)
        bank.update(measured, z[measured], R_CH5)
        for i in measured:
            filters[i].update(z[i])
    fx = np.array([f.x for f in filters])
    fP = np.array([f.P for f in filters])
    assert np.abs(bank.x - fx).max() <= x_rtol * np.abs(fx).max()
    assert np.abs(bank.P - fP).max() <= p_rtol * np.abs(fP).max()
    assert bank.sqrt_fallbacks.sum() == 0


def correlated_covariance(rng: np.random.Generator) -> np.ndarray:
    A = rng.normal(size=(6, 6)) * np.sqrt(np.diag(P0_CH3))[:, None]
    return A @ A.T + np.diag([1.0] * 3 + [1e-3] * 3)


def reconstructed(bank: UKFBank) -> np.ndarray:
    """Covariance spanned by the bank's sigma points: sum_i Wc_i (s_i - x)(s_i - x)^T."""
    d = bank.sigma_points() - bank.x[:, None, :]
    return np.einsum("s,nsi,nsj->nij", bank.weights.wc, d, d)


def test_default_sigma_points_reconstruct_p_and_compat_mode_does_not():
    rng = np.random.default_rng(1)
    P = np.stack([correlated_covariance(rng) for _ in range(4)])
    x = leo_catalogue(rng, 4)
    correct = UKFBank(x, P, Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0)
    compat = UKFBank(x, P, Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0, square_root="dissertation")
    np.testing.assert_allclose(reconstructed(correct), P, rtol=1e-6, atol=1e-8)
    upper = np.linalg.cholesky(P).swapaxes(1, 2)  # U with P = U^T U (scipy's default)
    np.testing.assert_allclose(reconstructed(compat), upper @ upper.swapaxes(1, 2), rtol=1e-6)
    assert np.abs(reconstructed(compat) - P).max() > 0.1 * np.abs(P).max()
    # For a diagonal covariance both conventions coincide.
    diag = UKFBank(
        x,
        np.repeat(P0_CH3[None], 4, 0),
        Q_CH3,
        alpha=1e-3,
        beta=2.0,
        kappa=-3.0,
        square_root="dissertation",
    )
    np.testing.assert_allclose(reconstructed(diag), np.repeat(P0_CH3[None], 4, 0), rtol=1e-6)


def test_compat_mode_collapses_velocity_variance_and_keeps_central_point():
    """The dissertation's filter: velocity variance 0.1 -> ~0.001 km^2/s^2 after one step of
    non-diagonal covariance, and an unmeasured estimate is the propagated central point."""
    rng = np.random.default_rng(2)
    x = leo_catalogue(rng, 50)
    kwargs = dict(alpha=1e-3, beta=2.0, kappa=-3.0)
    correct = UKFBank(x, np.repeat(P0_CH3[None], 50, 0), Q_CH3, **kwargs)
    compat = UKFBank(x, np.repeat(P0_CH3[None], 50, 0), Q_CH3, square_root="dissertation", **kwargs)
    for _ in range(2):
        correct.predict(100.0)
        compat.predict(100.0)
    vel_var = lambda b: np.diagonal(b.P, axis1=1, axis2=2)[:, 3:].mean()  # noqa: E731
    assert vel_var(correct) == pytest.approx(0.1, rel=0.02)
    assert 5e-4 < vel_var(compat) < 2e-3
    central = propagate(compat.x, 100.0)
    compat.predict(100.0)
    np.testing.assert_array_equal(compat.x, central)
    assert np.abs(compat.x_mean - compat.x).max() > 0  # the weighted mean differs


def test_sigma_weights():
    w = SigmaWeights(6, 1e-3, 2.0, -3.0)
    assert w.wm.sum() == pytest.approx(1.0, abs=1e-9)
    assert w.gamma == pytest.approx(np.sqrt(3e-6))
    with pytest.raises(ValueError, match="alpha"):
        SigmaWeights(6, 1.0, 2.0, -6.0)


def test_zero_measurement_noise_never_crashes():
    """Chapter 3 uses R = 0: filterpy fails at step 2; the bank keeps P PSD and finite."""
    rng = np.random.default_rng(3)
    truth = leo_catalogue(rng, 20)
    bank = UKFBank(
        truth + 1.0, np.repeat(P0_CH3[None], 20, 0), Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0
    )
    R = np.zeros((6, 6))
    for k in range(30):
        idx = np.arange(20) if k % 2 else np.arange(0, 20, 3)
        bank.update(idx, truth[idx], R)
        np.testing.assert_allclose(bank.x[idx], truth[idx], rtol=0, atol=1e-6)
        assert_psd(bank.P)
        bank.predict(100.0)
        truth = propagate(truth, 100.0)
        assert_psd(bank.P)
    assert np.isfinite(bank.x).all()


@pytest.mark.parametrize("square_root", ["cholesky", "dissertation"])
def test_long_gap_then_update_stays_psd(square_root):
    """Dissertation P0 unobserved for 288 steps (sigma points go wild), then measured."""
    rng = np.random.default_rng(4)
    truth = leo_catalogue(rng, 30)
    bank = UKFBank(
        truth,
        np.repeat(P0_CH3[None], 30, 0),
        Q_CH3,
        alpha=1e-3,
        beta=2.0,
        kappa=-3.0,
        square_root=square_root,
    )
    for _ in range(288):
        bank.predict(100.0)
        truth = propagate(truth, 100.0)
    assert_psd(bank.P)
    for R in (np.zeros((6, 6)), R_CH5):
        bank.update(np.arange(30), truth, R)
        assert_psd(bank.P)
        bank.predict(100.0)
        truth = propagate(truth, 100.0)
        assert_psd(bank.P)
        assert np.isfinite(bank.x).all()


def test_ten_thousand_steps_without_measurements():
    rng = np.random.default_rng(6)
    truth = leo_catalogue(rng, 10)
    bank = UKFBank(truth, np.repeat(P0_CH3[None], 10, 0), Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0)
    for _ in range(10_000):
        bank.predict(100.0)
    assert_psd(bank.P)
    assert np.isfinite(bank.x).all()


def test_hopeless_prior_update_is_accurate():
    """A 1e13 km^2 prior fused with a 0.1 km^2 measurement gives essentially R (Joseph form)."""
    rng = np.random.default_rng(8)
    A = rng.normal(size=(6, 6))
    P = (A @ A.T)[None] * 1e13
    bank = UKFBank(np.zeros((1, 6)) + 7000.0, P, Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0)
    z = np.array([[7000.0, 1.0, 2.0, 0.0, 7.5, 0.0]])
    bank.update([0], z, R_CH5)
    np.testing.assert_allclose(bank.P[0], R_CH5, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(bank.x[0], z[0], atol=1e-6)


def test_psd_square_root_fallbacks():
    good = np.diag([4.0, 1.0])
    singular = np.array([[1.0, 1.0], [1.0, 1.0]])
    indefinite = np.array([[1.0, 2.0], [2.0, 1.0]])
    S, P_used, fallback, repaired = psd_square_root(np.stack([good, singular, indefinite]))
    assert fallback.tolist() == [False, True, True]
    assert repaired.tolist() == [False, False, True]
    np.testing.assert_allclose(S[0] @ S[0].T, good)
    np.testing.assert_allclose(S[1] @ S[1].T, singular, atol=1e-12)
    np.testing.assert_allclose(S[2] @ S[2].T, P_used[2], atol=1e-12)
    np.testing.assert_allclose(P_used[2], [[1.5, 1.5], [1.5, 1.5]], atol=1e-12)  # clipped


def test_counters_and_input_errors():
    x = leo_catalogue(np.random.default_rng(9), 3)
    bad_P = np.repeat(P0_CH3[None], 3, 0)
    bad_P[1, 0, 0] = -5.0
    bank = UKFBank(x, bad_P, Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0)
    assert bank.psd_repairs.tolist() == [0, 1, 0]
    assert bank.sqrt_fallbacks.tolist() == [0, 1, 0]
    with pytest.raises(ValueError, match="distinct"):
        bank.update([0, 0], x[[0, 0]], R_CH5)
    with pytest.raises(ValueError, match="square_root"):
        UKFBank(x, bad_P, Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0, square_root="chol")
    with pytest.raises(ValueError, match="P0"):
        UKFBank(x, bad_P[:2], Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0)


def test_copy_is_independent():
    x = leo_catalogue(np.random.default_rng(10), 3)
    bank = UKFBank(x, np.repeat(P0_CH3[None], 3, 0), Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0)
    clone = bank.copy()
    clone.predict(100.0)
    clone.update([1], x[[1]], R_CH5)
    np.testing.assert_array_equal(bank.x, x)
    np.testing.assert_array_equal(bank.P, np.repeat(P0_CH3[None], 3, 0))
