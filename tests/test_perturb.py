"""Plant perturbations: validated specs, reproducible draws, exact factors on the model."""

import numpy as np
import pytest
from scipy.special import ndtr

from sailnav.errors import ConfigError
from sailnav.model.params import load_boat
from sailnav.model.perturb import (
    PERTURB_KEYS,
    NormalFactor,
    PerturbSpec,
    apply_factors,
    perturbed_boat,
)
from sailnav.model.yacht import OUTPUT_NAMES, YachtModel

BOAT = load_boat()
SRC = "scenario.toml"
STATES = [np.array([0, 0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0]),
          np.array([0, 0, 0.25, 0.7, 3.2, 0.12, 0.03, -0.05]),
          np.array([10, -4, -0.4, 2.5, 1.1, -0.3, -0.1, 0.2])]
INPUTS = [np.array([0.0, 0.3]), np.array([0.05, 0.6]), np.array([-0.3, 1.2])]
WIND = np.array([6.0, np.pi])

SPEC = {"hull_resistance": {"dist": "uniform", "half_width": 0.2},
        "sail_lift": {"dist": "normal", "sd": 0.1},
        "mass": 1.1,
        "added_mass": {"dist": "normal", "sd": 0.05, "truncate": 2.0}}


@pytest.fixture(scope="module")
def nominal():
    return YachtModel(BOAT)


def spec(data=None):
    return PerturbSpec.from_mapping(SPEC if data is None else data, SRC)


def test_draws_reproduce_and_differ_between_seeds():
    s = spec()
    a = s.draw(np.random.default_rng(7))
    assert a == s.draw(np.random.default_rng(7))
    b = s.draw(np.random.default_rng(8))
    assert a["hull_resistance"] != b["hull_resistance"]
    assert a["sail_lift"] != b["sail_lift"]
    assert a["mass"] == b["mass"] == 1.1
    assert list(a) == ["hull_resistance", "sail_lift", "mass", "added_mass"]


def test_draw_takes_one_number_per_key_whatever_is_stated():
    # A key's factor depends only on the generator and its own entry.
    full = spec().draw(np.random.default_rng(3))
    alone = spec({"sail_lift": SPEC["sail_lift"]}).draw(np.random.default_rng(3))
    assert alone["sail_lift"] == full["sail_lift"]
    rng = np.random.default_rng(3)
    spec().draw(rng)
    ref = np.random.default_rng(3)
    ref.random(len(PERTURB_KEYS))
    assert rng.random() == ref.random()


def test_factors_stay_in_their_stated_ranges():
    s = spec()
    rng = np.random.default_rng(0)
    draws = [s.draw(rng) for _ in range(4000)]
    for key, (lo, hi) in s.bounds().items():
        f = np.array([d[key] for d in draws])
        assert f.min() >= lo and f.max() <= hi, key
    hull = np.array([d["hull_resistance"] for d in draws])
    assert hull.min() < 0.81 and hull.max() > 1.19
    assert hull.std() == pytest.approx(0.2 / np.sqrt(3), rel=0.05)
    sail = np.array([d["sail_lift"] for d in draws])
    assert sail.mean() == pytest.approx(1.0, abs=0.01)
    assert sail.std() == pytest.approx(0.1, rel=0.05)  # the 3-sd cut removes 0.3 %
    am = np.array([d["added_mass"] for d in draws])
    assert am.min() >= 0.9 and am.max() <= 1.1


def test_normal_factor_inverts_the_cut_cdf():
    nf = NormalFactor(dist="normal", sd=0.1, truncate=3.0)
    lo = ndtr(-3.0)
    assert nf.factor(0.5) == pytest.approx(1.0, abs=1e-15)
    assert nf.factor((ndtr(1.0) - lo) / (1 - 2 * lo)) == pytest.approx(1.1, abs=1e-12)
    assert nf.factor(0.0) == pytest.approx(0.7, abs=1e-12)


def test_factor_one_is_bit_identical(nominal):
    boat = apply_factors(BOAT, dict.fromkeys(PERTURB_KEYS, 1.0), SRC)
    assert boat == BOAT
    model = YachtModel(boat)
    assert np.array_equal(model.M, nominal.M)
    for x, u in zip(STATES, INPUTS, strict=True):
        a, b = nominal.evaluate(x, u, WIND), model.evaluate(x, u, WIND)
        for k in OUTPUT_NAMES:
            assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("f", [2.0, 0.5])
def test_hull_resistance_factor_scales_the_hull_force_exactly(nominal, f):
    model = YachtModel(apply_factors(BOAT, {"hull_resistance": f}, SRC))
    for x, u in zip(STATES, INPUTS, strict=True):
        a, b = nominal.evaluate(x, u, WIND), model.evaluate(x, u, WIND)
        assert a["hull_resistance"] > 0
        assert b["hull_resistance"] == f * a["hull_resistance"]
        np.testing.assert_array_equal(b["hull"], f * a["hull"])
        np.testing.assert_array_equal(b["keel"], a["keel"])


def test_non_binary_factors_scale_to_rounding(nominal):
    boat = apply_factors(BOAT, {"hull_resistance": 1.1, "sail_lift": 0.9, "rudder_drag": 1.3},
                         SRC)
    model = YachtModel(boat)
    x, u = STATES[1], INPUTS[1]
    a, b = nominal.evaluate(x, u, WIND), model.evaluate(x, u, WIND)
    assert b["hull_resistance"] == pytest.approx(1.1 * a["hull_resistance"], rel=1e-13)
    assert b["sail_lift"] == pytest.approx(0.9 * a["sail_lift"], rel=1e-13)
    assert b["sail_drag"] == a["sail_drag"]
    # the rudder's drag table scales; its induced drag follows C_L and does not
    rud = BOAT.rudder
    q = 0.5 * BOAT.environment.rho_water * rud.area * a["rudder_speed"] ** 2
    cl = a["rudder_lift"] / q
    induced = q * cl**2 * rud.area / (2 * np.pi * rud.efficiency * rud.span**2)
    assert b["rudder_drag"] - induced == pytest.approx(1.3 * (a["rudder_drag"] - induced),
                                                       rel=1e-10)


def test_sail_and_keel_lift_factors(nominal):
    model = YachtModel(apply_factors(BOAT, {"sail_lift": 2.0, "keel_lift": 0.5}, SRC))
    x, u = STATES[1], np.array([0.05, 0.1])  # sheeted in: the sail has an angle of attack
    a, b = nominal.evaluate(x, u, WIND), model.evaluate(x, u, WIND)
    assert a["sail_aoa"] != 0 and a["keel_flow_angle"] != 0
    assert b["sail_lift"] == 2.0 * a["sail_lift"]
    assert b["sail_drag"] == a["sail_drag"]

    def keel_lift(o):  # the lift component of the keel's force, normal to its flow
        alpha = o["keel_flow_angle"]
        return o["keel"][0] * np.sin(alpha) + o["keel"][1] * np.cos(alpha)

    assert keel_lift(b) == pytest.approx(0.5 * keel_lift(a), rel=1e-12)
    assert abs(keel_lift(a)) > 100


def test_mass_and_inertia_factors_scale_the_rigid_body_mass_matrix(nominal):
    f = 1.25
    m_a = nominal.M - np.diag([BOAT.rigid_body.m] * 2 + [0, 0]) - np.array(
        [[0, 0, 0, 0], [0, 0, 0, 0],
         [0, 0, BOAT.rigid_body.Ixx, -BOAT.rigid_body.Ixz],
         [0, 0, -BOAT.rigid_body.Ixz, BOAT.rigid_body.Izz]])
    boat = apply_factors(BOAT, {"mass": f, "inertia_xx": 0.8, "inertia_zz": 1.5,
                                "inertia_xz": 2.0}, SRC)
    rb = boat.rigid_body
    assert (rb.m, rb.Ixx, rb.Izz, rb.Ixz) == (f * 25900.0, 0.8 * 133690.0, 1.5 * 24760.0,
                                              2.0 * 2180.0)
    m_rb = YachtModel(boat).M - m_a
    np.testing.assert_allclose(m_rb, [[f * 25900, 0, 0, 0], [0, f * 25900, 0, 0],
                                      [0, 0, 0.8 * 133690, -4360], [0, 0, -4360, 1.5 * 24760]],
                               rtol=1e-14, atol=1e-9)
    am = YachtModel(apply_factors(BOAT, {"added_mass": 0.5}, SRC)).M - (nominal.M - m_a)
    np.testing.assert_array_equal(am, 0.5 * m_a)


def test_righting_and_damping_factors():
    boat = apply_factors(BOAT, {"righting_moment": 0.9, "roll_damping": 2.0,
                                "yaw_damping": 0.5}, SRC)
    assert boat.righting.a == 0.9 * BOAT.righting.a
    assert boat.righting.b == 0.9 * BOAT.righting.b
    assert (boat.damping.roll, boat.damping.yaw) == (240000.0, 25000.0)


def weak_added_mass_boat():
    # A valid boat whose added mass alone is not positive definite: the rigid body's mass
    # keeps the total positive definite, until a mass factor takes it away.
    boat = BOAT.model_copy(update={"source": "weak.toml"})
    data = boat.model_dump()
    data["added_mass"]["Y_pdot"] = 90000.0
    from sailnav.model.params import BoatParams

    return BoatParams.model_validate(data).model_copy(update={"source": "weak.toml"})


def test_mass_factor_breaking_positive_definiteness_names_the_key():
    weak = weak_added_mass_boat()
    assert np.linalg.eigvalsh(weak.mass_matrix()).min() > 0
    apply_factors(weak, {"mass": 0.9}, SRC)
    with pytest.raises(ConfigError) as exc:
        apply_factors(weak, {"mass": 0.2}, SRC)
    assert exc.value.key == "plant.perturb.mass"
    assert exc.value.source == SRC
    msg = str(exc.value)
    assert SRC in msg and "'plant.perturb.mass'" in msg and "positive definite" in msg


@pytest.mark.parametrize(("factors", "key", "hint"), [
    ({"mass": 0.0}, "plant.perturb.mass", "[0.01, 10]"),
    ({"mass": -1.0}, "plant.perturb.mass", "[0.01, 10]"),
    ({"mass": float("nan")}, "plant.perturb.mass", "[0.01, 10]"),
    ({"mass": True}, "plant.perturb.mass", "[0.01, 10]"),
    ({"hull_drag": 1.1}, "plant.perturb.hull_drag", "unknown key"),
    ({"sail_lift": 5.0}, "plant.perturb.sail_lift", "sail.cl"),
    ({"rudder_drag": 3.0}, "plant.perturb.rudder_drag", "rudder.cd"),
    ({"hull_resistance": 1.0, "sail_drag": 5.0}, "plant.perturb.sail_drag", "sail.cd"),
])
def test_bad_factors_are_config_errors_naming_the_key(factors, key, hint):
    with pytest.raises(ConfigError) as exc:
        apply_factors(BOAT, factors, SRC)
    assert exc.value.key == key
    assert f"'{key}'" in str(exc.value) and hint in str(exc.value) and SRC in str(exc.value)


@pytest.mark.parametrize(("data", "key", "hint"), [
    ({"mas": 1.0}, "plant.perturb.mas", "unknown key"),
    ({"mass": "1.1"}, "plant.perturb.mass", "valid number"),
    ({"mass": 0.0}, "plant.perturb.mass", "greater than or equal to 0.01"),
    ({"mass": 11.0}, "plant.perturb.mass", "less than or equal to 10"),
    ({"mass": float("inf")}, "plant.perturb.mass", "finite"),
    ({"mass": {"dist": "gamma", "sd": 0.1}}, "plant.perturb.mass", 'dist = "uniform"'),
    ({"mass": {"dist": "uniform"}}, "plant.perturb.mass.half_width", "missing"),
    ({"mass": {"dist": "uniform", "half_width": 0.95}}, "plant.perturb.mass.half_width",
     "0.9"),
    ({"mass": {"dist": "uniform", "half_width": 0.1, "sd": 1}}, "plant.perturb.mass.sd",
     "unknown key"),
    ({"mass": {"dist": "normal", "sd": 0.4}}, "plant.perturb.mass", "sd * truncate"),
    ({"mass": {"dist": "normal", "sd": 0.1, "truncate": 9}}, "plant.perturb.mass.truncate",
     "less than or equal to 5"),
])
def test_bad_specs_name_the_key(data, key, hint):
    with pytest.raises(ConfigError) as exc:
        PerturbSpec.from_mapping(data, SRC)
    msg = str(exc.value)
    assert SRC in msg and f"'{key}'" in msg and hint in msg


def test_check_rejects_ranges_that_could_draw_a_non_physical_boat():
    weak = weak_added_mass_boat()
    wide = spec({"mass": {"dist": "uniform", "half_width": 0.5}})
    with pytest.raises(ConfigError, match="plant.perturb.mass"):
        wide.check(weak, SRC)
    spec({"mass": {"dist": "uniform", "half_width": 0.1}}).check(weak, SRC)
    # corners of the mass-matrix keys together: each alone is fine, together they are not
    both = spec({"mass": {"dist": "uniform", "half_width": 0.2},
                 "added_mass": {"dist": "uniform", "half_width": 0.2}})
    spec({"mass": {"dist": "uniform", "half_width": 0.2}}).check(weak, SRC)
    spec({"added_mass": {"dist": "uniform", "half_width": 0.2}}).check(weak, SRC)
    with pytest.raises(ConfigError, match="corner"):
        both.check(weak, SRC)
    everything = spec({k: {"dist": "uniform", "half_width": 0.2} for k in PERTURB_KEYS})
    everything.check(BOAT, SRC)
    with pytest.raises(ConfigError, match="plant.perturb.sail_lift"):
        spec({"sail_lift": {"dist": "uniform", "half_width": 0.9}}).check(
            BOAT.model_copy(update={"sail": BOAT.sail.model_copy(
                update={"cl": [c * 2.5 for c in BOAT.sail.cl]})}), SRC)


def test_perturbed_boat_and_the_fixed_case():
    boat, factors = perturbed_boat(BOAT, spec(), np.random.default_rng(5), SRC)
    assert boat.rigid_body.m == pytest.approx(1.1 * 25900.0, rel=1e-15)
    assert boat.hull.resistance_kN[4] == 0.675 * factors["hull_resistance"]
    assert boat.source == BOAT.source and boat.name == BOAT.name
    assert spec().is_random
    assert not spec({"mass": 1.2, "keel_drag": 0.9}).is_random
