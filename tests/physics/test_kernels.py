"""The compiled (numba) kernels against the numpy path they replace: each kernel on its own,
including the rows it must hand back (failed Cholesky, singular innovation, degenerate orbits),
then whole filters and whole episodes. The numpy path is the reference (it is checked against
filterpy, published examples and independent libraries elsewhere); "equal" here means to
1e-12 relative, the kernels' contract."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

from ssa_marl.estimation import UKFBank, psd_square_root
from ssa_marl.estimation import compiled as ukf_kernels
from ssa_marl.estimation.ukf import information_gain_nats
from ssa_marl.experiments import run_episode
from ssa_marl.physics import kernels, propagate
from ssa_marl.physics.constants import EARTH_RADIUS_KM
from ssa_marl.physics.earth import EarthModel
from ssa_marl.scenario import load_scenario
from tests.estimation.test_estimation import P0_CH3, Q_CH3, leo_catalogue


def on_both(fn):
    """``fn()`` with the numpy kernels, then with the numba ones."""
    results = {}
    for name in kernels.KERNELS:
        previous = kernels.set_kernel(name)
        try:
            results[name] = fn()
        finally:
            kernels.set_kernel(previous)
    return results["numpy"], results["numba"]


def assert_close(a, b, rtol=1e-12):
    """Equal to ``rtol`` relative to each array's largest magnitude (infinities exactly)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    finite = np.isfinite(a)
    np.testing.assert_array_equal(finite, np.isfinite(b))
    np.testing.assert_array_equal(a[~finite], b[~finite])
    scale = np.abs(a[finite]).max(initial=0.0)
    assert np.abs(a[finite] - b[finite]).max(initial=0.0) <= rtol * scale


def random_covariances(rng, count, n=6, scale=1.0):
    A = rng.normal(size=(count, n, n)) * scale
    return A @ np.swapaxes(A, 1, 2) + 1e-3 * np.eye(n)


def test_set_kernel_checks_its_argument_and_reports_the_previous_choice():
    with pytest.raises(ValueError, match="kernel must be one of numpy, numba, got 'fortran'"):
        kernels.set_kernel("fortran")
    previous = kernels.set_kernel("numba")
    try:
        assert kernels.compiled() and kernels.kernel() == "numba"
        assert kernels.set_kernel("numpy") == "numba" and not kernels.compiled()
    finally:
        kernels.set_kernel(previous)


@pytest.mark.parametrize("columns", [True, False])
def test_sigma_points_are_the_numpy_ones(columns):
    rng = np.random.default_rng(0)
    x, P = rng.normal(size=(7, 6)), random_covariances(rng, 7)

    def points():
        bank = UKFBank(x, P, Q_CH3, alpha=1e-3, beta=2.0, kappa=-3.0,
                       square_root="cholesky" if columns else "dissertation")  # fmt: skip
        return bank.kernels.name, bank.sigma_points()

    (name_a, a), (name_b, b) = on_both(points)
    assert (name_a, name_b) == ("numpy", "numba")  # a bank keeps the kernels it was built with
    assert_close(a, b, 1e-15)


def test_unscented_moments_with_a_shared_and_a_per_target_q():
    rng = np.random.default_rng(1)
    moved = rng.normal(size=(9, 13, 6)) * 1e3
    bank = UKFBank(moved[:, 0], random_covariances(rng, 9), Q_CH3, alpha=1e-3, beta=2, kappa=-3)
    w = bank.weights
    dev = moved - moved[:, :1]
    shift = np.einsum("s,nsj->nj", w.wm, dev)
    err = dev - shift[:, None]
    for Q in (Q_CH3[None], random_covariances(rng, 9)):
        mean, P = ukf_kernels.unscented_moments(moved, w.wm, w.wc, Q)
        reference = (np.swapaxes(err, 1, 2) * w.wc) @ err + Q
        assert_close(mean, moved[:, 0] + shift)
        assert_close(P, 0.5 * (reference + np.swapaxes(reference, 1, 2)), 1e-9)
        np.testing.assert_array_equal(P, np.swapaxes(P, 1, 2))


def test_cholesky_flags_the_rows_lapack_rejects_and_psd_square_root_repairs_them():
    rng = np.random.default_rng(2)
    P = random_covariances(rng, 6)
    P[1] = 0.0  # singular PSD (an R = 0 update)
    P[3] = np.diag([1.0, 1.0, -1e-3, 1.0, 1.0, 1.0])  # indefinite
    kept, P[4, 0, 0] = P[4, 0, 0], np.nan
    L, ok = ukf_kernels.cholesky_rows(P)
    np.testing.assert_array_equal(ok, [True, False, True, False, False, True])
    assert_close(L[ok], np.linalg.cholesky(P[ok]))
    P[4, 0, 0] = kept  # psd_square_root's input is finite
    a, b = on_both(lambda: psd_square_root(P))
    for x, y in zip(a, b, strict=True):
        assert_close(x, y)
    S, P_used, fallback, repaired = b
    np.testing.assert_array_equal(fallback, [False, True, False, True, False, False])
    np.testing.assert_array_equal(repaired, [False, False, False, True, False, False])
    assert_close(S @ np.swapaxes(S, 1, 2), P_used)


@pytest.mark.parametrize("square_root", ["cholesky", "dissertation"])
def test_full_state_update_information_gain_and_the_singular_fallback(square_root):
    rng = np.random.default_rng(3)
    count = 8
    truth = leo_catalogue(rng, count)
    R = np.diag([0.1] * 3 + [1e-6] * 3)

    def fuse(R_used):
        rng = np.random.default_rng(4)
        bank = UKFBank(truth + 0.3, random_covariances(rng, count), Q_CH3, alpha=1e-3, beta=2.0,
                       kappa=-3.0, square_root=square_root)  # fmt: skip
        prior = bank.P.copy()
        z = truth + rng.normal(size=truth.shape) * 0.1
        bank.update(np.array([5, 0, 2, 7]), z[[5, 0, 2, 7]], R_used)
        return bank.x, bank.P, bank.reinitialisations, information_gain_nats(prior, bank.P)

    for R_used in (R, np.zeros((6, 6))):  # R = 0: a singular posterior, an infinite gain
        a, b = on_both(lambda R_used=R_used: fuse(R_used))
        for x, y in zip(a[:3], b[:3], strict=True):
            assert_close(x, y)
        # ln |P+| of a nearly singular posterior is as sensitive as its smallest eigenvalue
        assert_close(a[3], b[3], 1e-5 if square_root == "dissertation" else 1e-12)
    P = random_covariances(rng, 3)
    posterior = P.copy()
    posterior[1] = 0.0  # a perfect measurement: infinite gain
    gains = ukf_kernels.information_gain(P, posterior)
    assert gains[1] == np.inf and gains[0] == gains[2] == 0.0
    a, b = on_both(lambda: information_gain_nats(P, posterior))
    assert_close(a, b)


def test_singular_innovation_rows_go_to_the_numpy_pseudo_inverse():
    rng = np.random.default_rng(5)
    P = random_covariances(rng, 4)
    P[2] = 0.0  # with R = 0 the innovation covariance S = 0 is singular
    x, z = rng.normal(size=(4, 6)), rng.normal(size=(4, 6))
    R = np.zeros((4, 6, 6))
    unused_root = np.zeros_like(P)  # the default filter's gain uses P itself
    x_post, _, singular, _ = ukf_kernels.full_state_update(x, P, unused_root, z, R, True, True)
    np.testing.assert_array_equal(singular, [False, False, True, False])
    assert_close(x_post[~singular], z[~singular], 1e-9)  # R = 0: the estimate is the measurement

    def fuse():
        bank = UKFBank(x, P, Q_CH3, alpha=1.0, beta=2.0, kappa=0.0)
        bank.update(np.arange(4), z, R)
        return bank.x, bank.P, bank.reinitialisations

    # The numba path hands target 2 alone to the pseudo-inverse; numpy's batched solve gives
    # all four to it (one singular matrix fails the batch), accurate to ~1e-12 only.
    a, b = on_both(fuse)
    for u, v in zip(a, b, strict=True):
        assert_close(u, v, 1e-10)


def test_visibility_inside_the_earth_with_and_without_an_elevation_mask():
    rng = np.random.default_rng(6)
    direction = rng.normal(size=(500, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    radius = rng.uniform(0.5 * EARTH_RADIUS_KM, 6 * EARTH_RADIUS_KM, 500)[:, None]
    targets = direction * radius

    def earth(elevation):
        return EarthModel.build("dissertation", [0.0, 45.0, -80.0], [0.0, 120.0, -30.0],
                                [0.0, 2.0, 0.5], greenwich_angle_deg=37.0, epoch=None,
                                min_elevation_deg=elevation)  # fmt: skip

    for elevation in (0.0, 10.0):
        for time_s in (0.0, 5000.0):
            a, b = on_both(lambda e=elevation, t=time_s: earth(e).visibility(targets, t))
            assert_close(a, b)
            np.testing.assert_array_equal(a > 0, b > 0)
            assert (b[radius[:, 0] < EARTH_RADIUS_KM] <= 0).all()
            assert 0.1 < (b > 0).mean() < 0.6


@pytest.mark.parametrize(
    ("square_root", "alpha", "kappa", "cycles"),
    [("cholesky", 1.0, 0.0, 100), ("cholesky", 1e-3, -3.0, 1), ("dissertation", 1.0, 0.0, 1),
     ("dissertation", 1e-3, -3.0, 1)],
)  # fmt: skip
def test_a_filter_bank_is_the_numpy_one(square_root, alpha, kappa, cycles):
    """The correct filter with alpha = 1 for 100 cycles; otherwise one cycle. The dissertation's
    alpha = 1e-3 puts the sigma points 1e-3 sigma apart, and weights of 1e5 amplify the
    round-off of the propagation (which the kernels do in another order) about tenfold per
    cycle, to ~1e-7 after 100 cycles; the dissertation's square root does the same at any
    alpha (its ``P - K S K^T`` loses definiteness). Measured for these two implementations;
    any two implementations differ so."""

    def run():
        rng = np.random.default_rng(7)
        count = 40
        truth = leo_catalogue(rng, count)
        bank = UKFBank(truth + rng.normal(size=truth.shape) * np.sqrt(np.diag(P0_CH3)),
                       np.repeat(P0_CH3[None], count, 0), Q_CH3, alpha=alpha, beta=2.0,
                       kappa=kappa, square_root=square_root)  # fmt: skip
        R = np.diag([0.1] * 3 + [0.01] * 3)
        for _ in range(cycles):
            measured = rng.choice(count, 3, replace=False)
            z = truth[measured] + rng.normal(size=(3, 6)) * np.sqrt(np.diag(R))
            bank.update(measured, z, R)
            bank.predict(100.0)
            truth = propagate(truth, 100.0)
        return bank.x, bank.P, bank.sqrt_fallbacks, bank.psd_repairs, bank.reinitialisations

    a, b = on_both(run)
    for x, y in zip(a, b, strict=True):
        assert_close(x, y)


COUNTS = ("measurements", "unique_targets_measured", "null_action_fraction",
          "failed_observation_fraction", "duplicate_tasking_fraction", "sqrt_fallbacks",
          "reinitialisations", "steps")  # fmt: skip


@pytest.mark.parametrize(
    ("scenario", "policy", "scheme"),
    [
        ("action_masking_study_corrected", "greedy", "decentralised"),
        ("environment_encoding_study_corrected", "random", "centralised"),
        ("mixed_sensor_network", "greedy", "decentralised"),
    ],
)
def test_whole_episodes_make_the_same_decisions_as_numpy(scenario, policy, scheme):
    """The same actions (every count equal) and the same covariances to the filters'
    conditioning (the previous test's amplified round-off: 1e-6 relative over 60 steps)."""
    loaded = load_scenario(scenario, {"targets.count": 20, "horizon_steps": 60})
    (metrics_a, series_a), (metrics_b, series_b) = on_both(
        lambda: run_episode(loaded, policy, scheme, 11)
    )
    assert {k: metrics_a[k] for k in COUNTS} == {k: metrics_b[k] for k in COUNTS}
    for key, value in metrics_a.items():
        assert_close(value, metrics_b[key], 1e-6)
    for key, value in series_a.items():
        assert_close(value, series_b[key], 1e-6)


def test_a_world_keeps_the_kernels_it_was_built_with():
    """Kernels are chosen once: ``set_kernel`` changes the worlds built afterwards (the next
    reset), never the objects of a world already built."""
    from ssa_marl.envs import SSAParallelEnv

    previous = kernels.set_kernel("numpy")
    try:
        env = SSAParallelEnv("action_masking_study_corrected", overrides={"targets.count": 5})
        env.reset(seed=0)
        kernels.set_kernel("numba")
        env.step(dict.fromkeys(env.agents, 0))
        cfg = env.world.config
        parts = (cfg.earth.kernels, cfg.filter_dynamics.kernels, env.world.bank.kernels)
        assert [k.name for k in parts] == ["numpy"] * 3
        env.reset(seed=0)
        cfg = env.world.config
        parts = (cfg.earth.kernels, cfg.filter_dynamics.kernels, env.world.bank.kernels)
        assert [k.name for k in parts] == ["numba"] * 3
    finally:
        kernels.set_kernel(previous)


def test_the_j2_integration_and_the_topocentric_elevation_are_the_numpy_ones():
    from ssa_marl.physics.propagators import j2
    from ssa_marl.physics.vectorised import elevation_margin

    rng = np.random.default_rng(7)
    radius = rng.uniform(6600.0, 42_500.0, (500, 1))
    r = rng.normal(size=(500, 3))
    r *= radius / np.linalg.norm(r, axis=1, keepdims=True)
    v = rng.normal(size=(500, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v *= rng.uniform(0.7, 1.2, (500, 1)) * np.sqrt(398600.4418 / radius)
    states = np.concatenate([r, v], axis=1)
    for dt in (100.0, -35.0, 3.0):
        a, b = (j2(states, dt, kernels.physics_kernels(name)) for name in kernels.KERNELS)
        assert_close(a[0], b[0])
        assert np.array_equal(a[1], b[1])
    sites = rng.normal(size=(7, 3))
    up = sites / np.linalg.norm(sites, axis=1, keepdims=True)
    numba = kernels.physics_kernels("numba").elevation_margin
    got = numba(r, EARTH_RADIUS_KM * up, up, 0.1)
    assert_close(elevation_margin(r, EARTH_RADIUS_KM * up, up, 0.1), got)
    assert (got > 0).any() and (got < 0).any()
