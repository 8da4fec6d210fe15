"""The linear covariance analysis against the unscented filter it stands in for, and its own
identities: STMs assembled the right way round, the maps to the horizon equal to stepping the
covariances there, the full-state posterior equal to the bank's update."""

from __future__ import annotations

import numpy as np
import pytest

from ssa_marl.estimation.linearised import (
    full_state_posterior,
    horizon_maps,
    measurement_jacobians,
    measurement_posterior,
    predict_covariances,
    trace_at_horizon,
    transition_matrices,
)
from ssa_marl.estimation.measurement import measurement_model, site_frames
from ssa_marl.estimation.ukf import UKFBank
from ssa_marl.physics.propagators import J2, TwoBody
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.state import trace_pos
from ssa_marl.sim.world import initial_world

DT_S = 100.0


def _world(count=8, seed=0):
    scenario = load_scenario("action_masking_study_corrected", {"targets.count": count})
    return initial_world(scenario, np.random.default_rng(seed))


def _bank(world, P):
    cfg = world.config
    return UKFBank(world.bank.x, P, cfg.Q, alpha=cfg.alpha, beta=cfg.beta, kappa=cfg.kappa,
                   dynamics=cfg.filter_dynamics)  # fmt: skip


def test_the_stm_of_straight_line_motion_is_exact():
    """Rows are the next state, columns the deviation now: a transposed STM fails this."""

    def drift(x, dt_s):
        return np.concatenate([x[:, :3] + dt_s * x[:, 3:], x[:, 3:]], axis=1), None

    x = np.array([[7000.0, 10.0, -3.0, 0.5, 7.5, -0.1]])
    F = transition_matrices(drift, x, 10.0, 3)
    expected = np.block([[np.eye(3), 10.0 * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]])
    assert F.shape == (3, 1, 6, 6)
    np.testing.assert_allclose(F, np.broadcast_to(expected, F.shape), atol=1e-8)


@pytest.mark.parametrize("dynamics", [TwoBody(), J2()], ids=["two_body", "j2"])
def test_small_covariances_grow_as_the_unscented_filter_grows_them(dynamics):
    """With covariances of 10 m the unscented transform is linear: 150 steps (4 hours) of the
    linear prediction match the bank's to 1e-5. The difference is the filter's second-order
    term, so it grows in proportion to the covariance (100 times larger at 100 m)."""
    world = _world()
    cfg = world.config
    F = transition_matrices(dynamics, world.bank.x, DT_S, 150)
    errors = []
    for scale in (1e-4, 1e-2):  # km^2: 10 m and 100 m
        P = np.broadcast_to(np.diag([scale] * 3 + [scale * 1e-6] * 3), world.bank.P.shape)
        bank = UKFBank(world.bank.x, P.copy(), cfg.Q * scale, alpha=cfg.alpha, beta=cfg.beta,
                       kappa=cfg.kappa, dynamics=dynamics)  # fmt: skip
        for _ in range(150):
            bank.predict(DT_S)
        linear = predict_covariances(F, P, cfg.Q * scale)[-1]
        errors.append(np.abs(linear - bank.P).max() / np.abs(bank.P).max())
    assert errors[0] < 1e-5
    assert 30 < errors[1] / errors[0] < 300


def test_the_scenarios_covariances_match_the_filter_to_two_percent():
    """At the masking study's scale (P0 of 1 km, 150 unmeasured steps: thousands of km^2) the
    filter is no longer linear; the positional traces still agree to 2 % (the stated
    tolerance of the planner's model)."""
    world = _world(count=20)
    cfg = world.config
    bank = world.bank.copy()
    F = transition_matrices(cfg.filter_dynamics, bank.x, DT_S, 150)
    linear = predict_covariances(F, bank.P, cfg.Q)
    for _ in range(150):
        bank.predict(DT_S)
    ratio = trace_pos(linear[-1]) / trace_pos(bank.P)
    assert trace_pos(bank.P).min() > 100.0  # grown far from P0
    assert np.abs(ratio - 1).max() < 0.02


def test_the_maps_to_the_horizon_equal_stepping_there():
    world = _world()
    cfg = world.config
    F = transition_matrices(cfg.filter_dynamics, world.bank.x, DT_S, 40)
    A, c = horizon_maps(F, cfg.Q)
    stepped = predict_covariances(F, world.bank.P, cfg.Q)
    np.testing.assert_allclose(
        trace_at_horizon(A[0], c[0], world.bank.P), trace_pos(stepped[-1]), rtol=1e-10
    )
    later = predict_covariances(F[25:], stepped[25], cfg.Q)  # from step 25 on
    np.testing.assert_allclose(
        trace_at_horizon(A[25], c[25], stepped[25]), trace_pos(later[-1]), rtol=1e-10
    )
    np.testing.assert_allclose(trace_at_horizon(A[40], c[40], stepped[40]), trace_pos(stepped[40]))


def test_the_full_state_posterior_is_the_banks_update():
    world = _world()
    cfg = world.config
    bank = world.bank.copy()
    for _ in range(30):
        bank.predict(DT_S)  # correlated priors of hundreds of km^2
    prior = bank.P.copy()
    bank.update(np.arange(bank.count), bank.x + 0.1, cfg.R)
    np.testing.assert_allclose(full_state_posterior(prior, cfg.R), bank.P, rtol=1e-7, atol=1e-12)
    assert (trace_pos(bank.P) < 0.3).all()  # R's positional trace bounds it


def _site():
    """A site on the equator at longitude 0, at time 0 (ECI = ECEF)."""
    (site,) = site_frames(np.array([[6378.1363, 0.0, 0.0]]), 7.292115e-5, np.array([[1.0, 0, 0]]))
    return site


def test_the_measurement_jacobians_are_the_analytic_ones():
    """Range, range rate, right ascension and declination differentiated by hand, at a target
    whose right ascension is just below 2 pi: a Jacobian without wrapped residuals is 1e6
    times too large there."""
    site = _site()
    x = np.array([[7000.0, -0.004, 900.0, 0.3, 7.2, 1.1], [6000.0, 3e3, -2e3, -1.0, 5.0, 4.0]])
    rho, w = x[:, :3] - site.position, x[:, 3:] - site.velocity
    r = np.linalg.norm(rho, axis=1, keepdims=True)
    u = rho / r
    radar = measurement_model("range_az_el", (0.02, 3e-4, 3e-4), range_rate=True)
    H = measurement_jacobians(radar, x, site)
    np.testing.assert_allclose(H[:, 0, :3], u, atol=1e-8)  # d range / d position
    np.testing.assert_allclose(H[:, 0, 3:], 0.0, atol=1e-8)
    rate = (w - np.sum(u * w, axis=1, keepdims=True) * u) / r  # d range rate / d position
    np.testing.assert_allclose(H[:, 3, :3], rate, atol=1e-8)
    np.testing.assert_allclose(H[:, 3, 3:], u, atol=1e-8)
    H = measurement_jacobians(measurement_model("ra_dec", (1e-5, 1e-5)), x, site)
    xy = rho[:, 0] ** 2 + rho[:, 1] ** 2
    d_ra = np.stack([-rho[:, 1] / xy, rho[:, 0] / xy, 0 * xy], axis=1)
    d_dec = (np.eye(3)[2] - u[:, 2:] * u) / (r * np.sqrt(xy)[:, None] / r)
    np.testing.assert_allclose(H[:, 0, :3], d_ra, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(H[:, 1, :3], d_dec, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(H[:, :, 3:], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "name, noise",
    [("range_az_el", (0.02, 3e-4, 3e-4)), ("ra_dec", (1e-5, 1e-5))],
    ids=["radar", "optical"],
)
def test_a_linearised_fix_is_the_unscented_update_at_small_covariances(name, noise):
    """The unscented update of a radar or a telescope 1,500 km away, against its linearisation:
    equal to 1e-7 of the prior with 10 m covariances, and the difference (second order) grows
    with the covariance, still below 1e-3 with 10 km. With H = I it is the full-state
    posterior."""
    site, model = _site(), measurement_model(name, noise)
    world = _world(count=6)
    x = world.bank.x.copy()
    x[:, :3] = site.position + 1500.0 * np.array([1.0, 0.3, 0.2])  # in view, 1,500 km away
    x[:, :3] += np.arange(6)[:, None] * np.array([10.0, -40.0, 25.0])
    errors = []
    for scale in (1e-4, 1.0, 100.0):
        P = np.broadcast_to(np.diag([scale] * 3 + [scale * 1e-4] * 3), (6, 6, 6)).copy()
        P[:, 0, 1] = P[:, 1, 0] = 0.3 * scale  # correlated
        cfg = world.config
        bank = UKFBank(x, P.copy(), cfg.Q, alpha=cfg.alpha, beta=cfg.beta, kappa=cfg.kappa)
        bank.update_nonlinear(np.arange(6), model.h(x, site), model, site)
        linear = measurement_posterior(P, measurement_jacobians(model, x, site), model.R)
        errors.append(np.abs(linear - bank.P).max() / np.abs(P).max())
    assert (trace_pos(linear) < 0.5 * trace_pos(P)).all()  # at 10 km the fix tells much
    assert errors[0] < 1e-7 and errors[0] < errors[1] < errors[2] < 1e-3
    R = world.config.R
    np.testing.assert_allclose(measurement_posterior(P, np.eye(6), R), full_state_posterior(P, R))
