"""Invariants of the model: energy dissipation, mirror symmetry, integrator agreement."""

import numpy as np
import pytest

from sailnav.model.yacht import YachtModel
from sailnav.sim.integrators import integrate_adaptive
from sailnav.sim.simulate import Plant, simulate


def const_wind(speed, direction_to):
    def sample(t):
        n = np.size(t)
        return np.column_stack([np.full(n, speed), np.full(n, direction_to)])

    return sample


@pytest.fixture(scope="module")
def model():
    return YachtModel()


def energy(model, x):
    """Kinetic energy with added mass plus the potential of the righting moment."""
    nu, phi = x[4:], x[2]
    a, b = model.boat.righting.a, model.boat.righting.b
    c = 180.0 / np.pi
    return 0.5 * nu @ model.M @ nu + a * c**2 * phi**3 / 3 + b * c * phi**2 / 2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_energy_never_increases_without_wind_or_inputs(model, seed):
    rng = np.random.default_rng(seed)
    x0 = np.r_[
        0,
        0,
        rng.uniform(-0.3, 0.3),
        rng.uniform(-np.pi, np.pi),
        rng.uniform(0.5, 4),
        rng.uniform(-1, 1),
        rng.uniform(-0.2, 0.2),
        rng.uniform(-0.2, 0.2),
    ]
    plant = Plant(model, const_wind(0.0, np.pi), dt=0.01)
    res = simulate(plant, x0, lambda t, x: [0.0, 0.0], 20.0, 0.1)
    e = np.array([energy(model, x) for x in res.x])
    assert res.status == "completed"
    assert np.all(np.diff(e) <= 1e-9 * e[0])
    assert e[-1] < 0.5 * e[0]


def test_mirror_symmetry_without_righting_asymmetry():
    model = YachtModel().variant(righting_asymmetry=False)
    rng = np.random.default_rng(3)
    x0 = np.array([0, 0, 0.05, 0.4, 3.0, 0.1, 0.02, 0.03])
    mirror = np.array([1, -1, -1, -1, 1, -1, -1, -1.0])
    steps = rng.uniform([-0.5, 0.2], [0.5, 1.2], size=(60, 2))

    def run(x0, alpha_tw, sign):
        plant = Plant(model, const_wind(4.0, alpha_tw), dt=0.05)
        k = iter(range(10**6))
        return simulate(plant, x0, lambda t, x: steps[next(k)] * [sign, 1.0], 12.0, 0.2).x

    a = run(x0, 2.6, 1.0)
    b = run(mirror * x0, -2.6, -1.0)
    np.testing.assert_allclose(b, a * mirror, atol=1e-9)


def test_mirror_asymmetry_is_the_righting_term(model):
    """With the phi^2 term on, mirrored steady heels differ (slightly)."""
    from sailnav.model.vpp import trim

    s1 = trim(model, 10.0, np.pi, np.pi / 2, np.deg2rad(20))
    s2 = trim(model, 10.0, np.pi, -np.pi / 2, np.deg2rad(20))
    assert abs(s1["phi"] + s2["phi"]) > 1e-4
    assert abs(abs(s1["phi"]) - abs(s2["phi"])) < np.deg2rad(0.5)


def test_rk4_agrees_with_adaptive_integrator_on_the_authors_demo(model):
    """40 s of the authors' demo manoeuvre: RK4 at 0.05 s vs DOP853 at rtol 1e-10."""
    wind = const_wind(10.0, np.pi)
    dt_c = 0.2
    plant = Plant(model, wind, dt=0.05)
    x0 = np.array([0, 0, 0, np.pi / 2, 3, 0, 0, 0.0])

    def law(t, x):
        return [np.clip(-0.5 * (x[3] + np.pi / 2), -np.pi / 3, np.pi / 3), np.pi / 6]

    res = simulate(plant, x0, law, 40.0, dt_c)
    ref = integrate_adaptive(model, x0, res.u, res.t, wind)
    err = np.abs(res.x - ref)
    assert np.max(err[:, :2]) < 1e-3  # positions, m
    assert np.max(err[:, 2:4]) < 1e-5  # angles, rad
    assert np.max(err[:, 4:]) < 1e-4  # rates (m/s, rad/s)


@pytest.mark.parametrize("course_deg", [90.0, -60.0, 135.0])
def test_steady_sailing_state_holds_the_course_over_ground(model, course_deg):
    from sailnav.model.vpp import steady_sailing_state

    x, u = steady_sailing_state(model, 4.0, np.pi, np.deg2rad(course_deg))
    xdot = np.asarray(model.f(x, u, [4.0, np.pi], np.zeros(4))).ravel()
    np.testing.assert_allclose(xdot[4:], 0, atol=1e-7)
    assert np.rad2deg(np.arctan2(xdot[1], xdot[0])) == pytest.approx(course_deg, abs=1e-8)
