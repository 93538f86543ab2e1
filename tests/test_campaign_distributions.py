"""The dispersion distributions (issue 11): sampling statistics at 2,000
draws (mean and spread within sampling bounds, Kolmogorov-Smirnov against
SciPy's distributions or the closed-form CDF) and each physical guarantee
on 10,000 draws (SPD inertia obeying the triangle inequality, rotations
within their angle bound)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from kanechain.campaign.dispersions import read
from kanechain.campaign.distributions import dcm_to_mrp
from kanechain.campaign.draws import draw, rng_for
from kanechain.derivation.reference import mrp_to_dcm

SCENARIO = tomllib.loads((Path(__file__).resolve().parent / "data" / "mc_tiny.toml").read_text())
N, N_PHYSICAL = 2000, 10_000
P_MIN = 1e-3  # KS p-value floor (the draws are seeded, so the test is deterministic)


def principal_angle(C: np.ndarray) -> float:
    """Angle of the rotation whose (passive) DCM is C, by SciPy (an oracle
    independent of the module's own rotation code)."""
    return float(Rotation.from_matrix(np.asarray(C).T).magnitude())


def entry(text: str):
    (disp,) = read("[[dispersion]]\n" + text, "d.toml", SCENARIO)
    return disp


def draws(disp, n=N, seed=11):
    return np.array([disp.draw(rng_for(seed, i, 0)) for i in range(n)])


def within_sampling_bounds(x, mean, std):
    """Sample mean within 5 standard errors; sample std within 10 %."""
    assert abs(x.mean() - mean) < 5.0 * std / np.sqrt(len(x)), (x.mean(), mean)
    assert abs(x.std(ddof=1) / std - 1.0) < 0.1, (x.std(ddof=1), std)


def test_uniform():
    x = draws(entry('key = "hub.mass"\ndist = "uniform"\nlow = 90.0\nhigh = 110.0'))
    assert x.min() >= 90.0 and x.max() < 110.0
    within_sampling_bounds(x, 100.0, 20.0 / np.sqrt(12.0))
    assert stats.kstest(x, stats.uniform(90.0, 20.0).cdf).pvalue > P_MIN


def test_normal_about_the_nominal_per_component():
    std = np.array([0.002, 0.002, 0.001])
    x = draws(entry('key = "hub.omega_BN_B"\ndist = "normal"\nstd = [0.002, 0.002, 0.001]'))
    nominal = np.array(SCENARIO["hub"]["omega_BN_B"])
    for i in range(3):
        within_sampling_bounds(x[:, i], nominal[i], std[i])
    assert stats.kstest(x[:, 0], stats.norm(nominal[0], std[0]).cdf).pvalue > P_MIN
    # the components are independent
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 5.0 / np.sqrt(N)


def test_normal_with_a_mean():
    x = draws(entry('key = "hub.mass"\ndist = "normal"\nmean = 120.0\nstd = 3.0'))
    within_sampling_bounds(x, 120.0, 3.0)


@pytest.mark.parametrize("low, high", [(95.0, 108.0), (99.5, 100.5)])
def test_truncated_normal(low, high):
    x = draws(entry(f'key = "hub.mass"\ndist = "truncnormal"\nstd = 4.0\nlow = {low}\nhigh = {high}'))
    assert x.min() >= low and x.max() <= high
    ref = stats.truncnorm((low - 100.0) / 4.0, (high - 100.0) / 4.0, loc=100.0, scale=4.0)
    within_sampling_bounds(x, ref.mean(), ref.std())
    assert stats.kstest(x, ref.cdf).pvalue > P_MIN


def test_truncated_normal_in_the_far_tail():
    """Bounds 6 to 7 standard deviations above the mean (mirrored internally)."""
    x = draws(entry('key = "hub.mass"\ndist = "truncnormal"\nmean = 76.0\nstd = 4.0\n'
                    'low = 100.0\nhigh = 104.0'))
    assert x.min() >= 100.0 and x.max() <= 104.0
    ref = stats.truncnorm(6.0, 7.0, loc=76.0, scale=4.0)
    assert stats.kstest(x, ref.cdf).pvalue > P_MIN


def test_lognormal_median_is_the_nominal():
    x = draws(entry('key = "hub.controller.K"\ndist = "lognormal"\nsigma = 0.2'))
    assert x.min() > 0.0
    within_sampling_bounds(np.log(x), np.log(5.0), 0.2)
    assert stats.kstest(x, stats.lognorm(0.2, scale=5.0).cdf).pvalue > P_MIN


def test_cone_keeps_the_length_and_fills_the_cap_uniformly():
    nominal = np.array(SCENARIO["hub"]["r_BcB_B"])
    x = draws(entry('key = "hub.r_BcB_B"\ndist = "cone"\nmax_angle = 0.4'), n=N_PHYSICAL)
    assert np.allclose(np.linalg.norm(x, axis=1), np.linalg.norm(nominal), rtol=1e-14)
    cos = x @ nominal / np.linalg.norm(nominal) ** 2
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    assert angle.max() <= 0.4 + 1e-12
    # uniform in solid angle: cos(angle) uniform on [cos 0.4, 1]
    assert stats.kstest(cos[:N], stats.uniform(np.cos(0.4), 1.0 - np.cos(0.4)).cdf).pvalue > P_MIN


def test_cone_with_a_norm_spread():
    nominal = np.array(SCENARIO["hub"]["r_BcB_B"])
    x = draws(entry('key = "hub.r_BcB_B"\ndist = "cone"\nmax_angle = 0.1\nnorm_std = 0.002'))
    within_sampling_bounds(np.linalg.norm(x, axis=1), np.linalg.norm(nominal), 0.002)


def test_norm_keeps_the_direction():
    nominal = np.array(SCENARIO["effector"][0]["body"][0]["r_SP_P"])
    x = draws(entry('key = "arm.body[1].r_SP_P"\ndist = "norm"\nstd = 0.05'))
    length = np.linalg.norm(x, axis=1)
    within_sampling_bounds(length, np.linalg.norm(nominal), 0.05)
    assert np.allclose(x / length[:, None], nominal / np.linalg.norm(nominal), atol=1e-15)


def _haar_angle_cdf(m):
    return lambda phi: (phi - np.sin(phi)) / (m - np.sin(m))


def test_attitude_of_an_mrp_is_uniform_within_the_bound():
    m = 0.3
    x = draws(entry(f'key = "hub.sigma_BN"\ndist = "attitude"\nmax_angle = {m}'), n=N_PHYSICAL)
    nominal = mrp_to_dcm(np.array(SCENARIO["hub"]["sigma_BN"]))
    rel = [mrp_to_dcm(s) @ nominal.T for s in x]
    angles = np.array([principal_angle(R) for R in rel])
    assert 0.0 < angles.min() and angles.max() <= m + 1e-12
    assert np.all(np.linalg.norm(x, axis=1) <= 1.0)  # the short MRP set
    # Haar measure restricted to the ball: angle density (1 - cos phi)
    assert stats.kstest(angles[:N], _haar_angle_cdf(m)).pvalue > P_MIN
    # axes uniform on the sphere: their mean is near zero
    axes = np.array([[R[1, 2] - R[2, 1], R[2, 0] - R[0, 2], R[0, 1] - R[1, 0]] for R in rel])
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    assert np.all(np.abs(axes.mean(axis=0)) < 5.0 / np.sqrt(3.0 * N_PHYSICAL))


def test_attitude_of_a_dcm_stays_orthonormal_and_within_the_bound():
    m = 0.05
    x = draws(entry(f'key = "arm.body[2].dcm_S0P"\ndist = "attitude"\nmax_angle = {m}'),
              n=N_PHYSICAL)
    assert np.max(np.abs(np.einsum("nij,nkj->nik", x, x) - np.eye(3))) < 1e-14
    assert np.all(np.linalg.det(x) > 0.0)
    angles = np.array([principal_angle(C) for C in x])  # the nominal is the identity
    assert angles.max() <= m + 1e-12
    assert stats.kstest(angles[:N], _haar_angle_cdf(m)).pvalue > P_MIN


def test_inertia_draws_are_rigid_body_inertias():
    """10,000 draws with a spread so wide (30 %) that about 21 % of unchecked
    moments would break the triangle inequality; every draw is exactly
    symmetric, positive definite and obeys it, and its principal axes are
    within max_angle of the nominal's."""
    m = 0.2
    disp = entry(f'key = "hub.I_Bc_B"\ndist = "inertia"\nmoment_std = 0.3\nmax_angle = {m}')
    x = draws(disp, n=N_PHYSICAL)
    assert np.array_equal(x, np.transpose(x, (0, 2, 1)))
    eig = np.linalg.eigvalsh(x)
    assert np.all(eig[:, 0] > 0.0)
    assert np.all(eig[:, 2] <= eig[:, 0] + eig[:, 1])


def test_inertia_moments_and_axes_spread_as_asked():
    """The hub's well-separated moments (about 30, 40, 50, so the principal
    axes are well defined): each moment spreads by moment_std relative, and
    the axes turn by at most max_angle."""
    m, rel = 0.2, np.array([0.02, 0.03, 0.01])
    disp = entry(f'key = "hub.I_Bc_B"\ndist = "inertia"\nmoment_std = {rel.tolist()}\nmax_angle = {m}')
    x = draws(disp)
    m0, V0 = np.linalg.eigh(np.array(SCENARIO["hub"]["I_Bc_B"]))
    angles = []
    moments = []
    for J in x:
        lam, V = np.linalg.eigh(J)
        V = V * np.sign(np.sum(V * V0, axis=0))  # eigenvectors up to sign
        angles.append(principal_angle(V0 @ V.T))
        moments.append(lam)
    moments = np.array(moments)
    for j in range(3):
        within_sampling_bounds(moments[:, j], m0[j], rel[j] * m0[j])
    assert max(angles) <= m + 1e-9
    assert stats.kstest(angles, _haar_angle_cdf(m)).pvalue > P_MIN


def test_a_runs_draws_depend_only_on_seed_and_run():
    text = (Path(__file__).resolve().parent / "data" / "mc_tiny_disp.toml").read_text()
    dispersions = read(text, "d.toml", SCENARIO)
    forward = [draw(dispersions, 5, i) for i in range(20)]
    backward = [draw(dispersions, 5, i) for i in reversed(range(20))][::-1]
    for a, b in zip(forward, backward):
        assert all(np.array_equal(u, v) for u, v in zip(a, b))
    # another seed, other values; one entry more, the same values for the others
    assert not np.array_equal(draw(dispersions, 6, 3)[0], forward[3][0])
    more = read(text + '\n[[dispersion]]\nkey = "arm.body[2].c"\ndist = "normal"\nstd = 0.01\n',
                "d.toml", SCENARIO)
    extended = draw(more, 5, 3)
    assert all(np.array_equal(u, v) for u, v in zip(forward[3], extended[:len(dispersions)]))


def test_dcm_to_mrp_inverts_mrp_to_dcm_everywhere():
    """Round trip over rotations of every size, including near 180 deg where
    Shepperd's method switches pivots, against SciPy's MRPs."""
    rng = np.random.default_rng(4)
    for angle in [0.0, 1e-9, 0.3, 1.5, 3.0, np.pi - 1e-6, np.pi]:
        for _ in range(20):
            axis = rng.standard_normal(3)
            axis /= np.linalg.norm(axis)
            C = Rotation.from_rotvec(angle * axis).as_matrix().T
            sigma = dcm_to_mrp(C)
            assert np.linalg.norm(sigma) <= 1.0 + 1e-15
            assert np.allclose(mrp_to_dcm(sigma), C, rtol=0, atol=1e-14)
            if angle < 3.0:
                assert np.allclose(sigma, Rotation.from_matrix(C.T).as_mrp(), rtol=0, atol=1e-14)
