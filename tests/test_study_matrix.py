"""The study matrix: factorial cells from axes of named levels, validated on load."""

from __future__ import annotations

from pathlib import Path

import pytest

from sailnav.errors import ConfigError
from sailnav.study.spec import MAX_MATRIX_CELLS, load_study

DATA = Path(__file__).parent / "data"
STUDIES = Path(__file__).parents[1] / "src" / "sailnav" / "data" / "studies"
TINY = DATA / "tiny_scenario.toml"

HEAD = f"""
name = "m"
n_seeds = 2
[[controllers]]
kind = "los"
[[controllers]]
kind = "los"
label = "los2"
los = {{ corridor = 4.0 }}
[matrix]
base = "{TINY}"
overrides = {{ duration = 4.0 }}
"""

AXES = """
[[matrix.axes]]
name = "wind"
[[matrix.axes.levels]]
name = "calm_ish"
overrides = { wind = { speed = 3.0 } }
[[matrix.axes.levels]]
name = "strong"
overrides = { wind = { speed = 6.0 }, duration = 5.0 }
[[matrix.axes]]
name = "sensing"
levels = [{ name = "perfect" },
          { name = "realistic", overrides = { sensing = { preset = "realistic" } } }]
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


def test_matrix_cells_are_the_product_of_the_levels(tmp_path):
    st = load_study(_write(tmp_path, HEAD + AXES))
    names = ["calm_ish-perfect", "calm_ish-realistic", "strong-perfect", "strong-realistic"]
    assert st.scenario_names == names
    assert len(st.cells) == 8 and len(st.tasks()) == 16
    by = {(c.scenario_name, c.controller): c for c in st.cells}
    c = by[("strong-realistic", "los2")]
    assert c.factors == (("wind", "strong"), ("sensing", "realistic"))
    assert c.scenario.wind.speed == 6.0
    assert c.scenario.duration == 5.0  # the level's override comes after the matrix's
    assert c.scenario.sensing.preset == "realistic"
    assert c.scenario.controller.los.corridor == 4.0
    assert by[("calm_ish-perfect", "los")].scenario.duration == 4.0
    assert by[("calm_ish-perfect", "los")].scenario.sensing.preset == "perfect"
    resolved = st.resolved()["cells"]
    assert resolved[0]["factors"] == {"wind": "calm_ish", "sensing": "perfect"}


def test_extra_cells_follow_the_matrix_and_a_level_may_change_the_file(tmp_path):
    other = tmp_path / "other.toml"
    other.write_text(TINY.read_text().replace('name = "tiny"', 'name = "other"')
                     .replace("drift = 0.02056", "drift = -0.05"))
    text = HEAD + AXES.replace('name = "strong"\n', f'name = "strong"\npath = "{other}"\n')
    text += f'[[scenarios]]\npath = "{TINY}"\nname = "extra"\n'
    st = load_study(_write(tmp_path, text))
    assert st.scenario_names[-1] == "extra"
    by = {(c.scenario_name, c.controller): c.scenario for c in st.cells}
    assert by[("strong-perfect", "los")].wind.drift == -0.05
    assert by[("strong-perfect", "los")].duration == 5.0  # matrix + level overrides apply
    assert by[("calm_ish-perfect", "los")].wind.drift == 0.02056
    assert by[("extra", "los")].duration == 6.0  # extra cells: not the matrix's overrides
    assert [c.factors for c in st.cells if c.scenario_name == "extra"] == [(), ()]


@pytest.mark.parametrize("text, key, needle", [
    (HEAD + AXES.replace('name = "perfect"', 'name = "perfect", noise = 1'),
     "matrix.axes.1.levels.0.noise", "allowed keys: name, path, overrides"),
    (HEAD + AXES.replace('"realistic", overrides', '"perfect", overrides'),
     "matrix.axes.1", "used twice"),
    (HEAD + AXES.replace('name = "sensing"', 'name = "wind"'), "matrix", "used twice"),
    (HEAD + AXES.replace('name = "strong"', 'name = "str-ong"'),
     "matrix.axes.0.levels.1.name", "no '-'"),
    (HEAD + AXES.replace("speed = 6.0", "speed = -6.0"),
     "matrix.axes.0.levels.1.overrides", "do not validate"),
    ((HEAD + AXES).replace("duration = 4.0", "duration = -4.0"), "matrix.overrides",
     "do not validate"),
    (HEAD.replace(str(TINY), str(DATA / "missing.toml")) + AXES, "matrix.base", "not found"),
    (HEAD + "[[matrix.axes]]\nname = 'a'\nlevels = []\n", "matrix.axes.0.levels",
     "at least 1"),
    (HEAD + AXES.replace('name = "sensing"', 'name = "controller"'), "matrix.axes.1.name",
     "reserved"),
    (HEAD.split("[matrix]")[0], None, "no cell"),
])
def test_bad_matrices_name_the_key(tmp_path, text, key, needle):
    with pytest.raises(ConfigError) as exc:
        load_study(_write(tmp_path, text))
    msg = str(exc.value)
    assert needle in msg, msg
    assert "m.toml" in msg
    if key is not None:
        assert key in msg, msg


def test_two_levels_of_a_cell_cannot_both_set_the_file(tmp_path):
    text = HEAD + AXES.replace('name = "strong"\n', f'name = "strong"\npath = "{TINY}"\n')
    text = text.replace('{ name = "perfect" }', f'{{ name = "perfect", path = "{TINY}" }}')
    with pytest.raises(ConfigError, match=r"matrix\.axes\.1\.levels\.0\.path.*both set"):
        load_study(_write(tmp_path, text))


def test_too_many_cells_are_refused_before_anything_loads(tmp_path):
    levels = ", ".join(f'{{ name = "l{i}" }}' for i in range(101))
    text = HEAD + "".join(f'[[matrix.axes]]\nname = "a{j}"\nlevels = [{levels}]\n'
                          for j in range(2))
    with pytest.raises(ConfigError, match=f"10201 cells.*at most {MAX_MATRIX_CELLS}"):
        load_study(_write(tmp_path, text))


def test_shipped_robustness_matrix():
    st = load_study(STUDIES / "robustness.toml")
    assert st.spec.n_seeds == 50
    assert st.controller_names == ["baseline", "aware", "los"]
    matrix = [n for n in st.scenario_names if not n.startswith("mission_")]
    assert len(matrix) == 7 * 3 * 2
    assert st.scenario_names[-2:] == ["mission_windward_leeward", "mission_triangle"]
    by = {(c.scenario_name, c.controller): c for c in st.cells}
    for name in matrix:
        sc = by[(name, "aware")].scenario
        assert sc.duration == 90.0 and sc.goal.on_arrival == "stop", name
    veer = by[("veer-pm20-realistic", "baseline")]
    assert veer.scenario.wind.drift == pytest.approx(0.02056)
    assert veer.scenario.sensing.preset == "realistic"
    assert veer.factors == (("wind", "veer"), ("plant", "pm20"), ("sensing", "realistic"))
    pert = by[("sigma10-pm10-perfect", "los")].scenario.plant.perturb
    assert pert.model_dump()["sail_lift"]["half_width"] == 0.1
    unexpected = by[("unexpected-nominal-perfect", "aware")].scenario
    assert unexpected.wind.drift == 0.0 and unexpected.planner.drift == pytest.approx(-0.11906)
    mission = by[("mission_triangle", "aware")].scenario
    assert mission.duration == 300.0 and mission.mission is not None
    # the paper's own case is unchanged
    assert load_study(STUDIES / "comparison_200.toml").cells[0].scenario.duration == 45
