"""The support-pressure fields of a scenario (issue 20): a grid's values obey the loader's rules
for every number (finite, not subnormal), every ``[true_object]`` error names
``true_object.<field>`` and is checked against the plant's whole package, and the corner loads
keep the centre of pressure strictly inside the footprint. Each refusal is one line, exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from pushmpc.cli import main
from pushmpc.model.limit_surface import LimitSurface
from pushmpc.scenario import ScenarioError, scenario_from_dict

_LINE = '[[task.segments]]\nkind = "line"\nlength = 1.0\n'


def _data(obj: dict | None = None, true: dict | None = None) -> dict:
    data: dict = {"task": {"segments": [{"kind": "line", "length": 1.0}]}}
    if obj is not None:
        data["object"] = obj
    if true is not None:
        data["true_object"] = true
    return data


def _error(data: dict) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def _cli(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str) -> str:
    p = tmp_path / "bad.toml"
    p.write_text(text, encoding="utf-8")
    out = tmp_path / "never"
    assert main(["run", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()
    return err


@pytest.mark.parametrize("section", ["object", "true_object"])
@pytest.mark.parametrize("value", ["5e-324", "-5e-324", "2e-308"])
def test_a_subnormal_grid_value_is_refused_naming_the_cell(tmp_path, capsys, section,
                                                           value) -> None:
    """A subnormal float is refused everywhere, the nested grid included (it was accepted)."""
    err = _cli(tmp_path, capsys, f"[{section}]\npressure_grid = [[1.0, {value}], [0.5, 0.0]]\n"
               + _LINE)
    assert f"{section}.pressure_grid[0][1]: " in err and "subnormal" in err
    # the smallest normal float and zero are fine
    sc = scenario_from_dict(_data(**{"obj" if section == "object" else "true":
                                     {"pressure_grid": [[1.0, 2.3e-308], [0.0, 1.0]]}}))
    assert sc.plant_object.pressure_grid == ((1.0, 2.3e-308), (0.0, 1.0))


@pytest.mark.parametrize("section", ["object", "true_object"])
def test_a_grid_of_huge_values_is_scale_free(section) -> None:
    """Any positive scale is allowed; 1e308s overflowed the normalization (m_max = nan)."""
    key = "obj" if section == "object" else "true"
    sc = scenario_from_dict(_data(**{key: {"pressure_grid": [[1.7e308, 1.7e308],
                                                            [0.0, 1.7e308]]}}))
    ref = scenario_from_dict(_data(**{key: {"pressure_grid": [[1.0, 1.0], [0.0, 1.0]]}}))
    a, b = LimitSurface.for_object(sc.plant_object), LimitSurface.for_object(ref.plant_object)
    assert a.m_max == pytest.approx(b.m_max, rel=1e-12)


@pytest.mark.parametrize(("true", "field", "needle"), [
    ({"com_offset": [0.2, 0.0]}, "true_object.com_offset", "negative at a corner"),
    ({"pressure": "corners", "com_offset": [0.2, 0.0]}, "true_object.com_offset",
     "not strictly inside"),
    ({"pressure_grid": [[1.0, -1.0]]}, "true_object.pressure_grid[0][1]", ">= 0"),
    ({"pressure_grid": [[0.0, 0.0]]}, "true_object.pressure_grid", "all cells are zero"),
    ({"pressure_grid": [[1.0], [1.0, 2.0]]}, "true_object.pressure_grid[1]", "rectangular"),
    ({"pressure": "corners", "pressure_grid": [[1.0]]}, "true_object.pressure_grid",
     "cannot be combined"),
    ({"pressure_grid": [[1.0, "a"]]}, "true_object.pressure_grid[0][1]", "number"),
    ({"mass": 0.0}, "true_object.mass", "out of range"),
])
def test_true_object_errors_name_true_object(tmp_path, capsys, true, field, needle) -> None:
    """Every message about a [true_object] field names true_object.<field> (they said object.…,
    the section that is fine)."""
    msg = _error(_data(true=true))
    assert msg.startswith(f"{field}: ") and needle in msg, msg
    assert "object." not in msg.replace("true_object.", "")


def test_true_object_is_checked_against_the_whole_plant_package(tmp_path, capsys) -> None:
    """A [true_object] offset is checked against the package's real size (it was checked
    against the default 0.3 m box), and a combination of an [object] offset with a
    [true_object] grid is a one-line ScenarioError naming true_object (it was a bare
    ValueError naming object.…, exit 1)."""
    sc = scenario_from_dict(_data(obj={"size": [0.6, 0.6]}, true={"com_offset": [0.06, 0.0]}))
    assert sc.plant_object.com_offset == (0.06, 0.0) and sc.object.com_offset == (0.0, 0.0)
    msg = _error(_data(obj={"size": [0.2, 0.2]}, true={"com_offset": [0.04, 0.0]}))
    assert msg.startswith("true_object.com_offset: ") and "(got 1.200)" in msg
    msg = _error(_data(obj={"com_offset": [0.02, 0.0]}, true={"pressure_grid": [[1.0]]}))
    assert msg.startswith("true_object.pressure_grid: ") and "true_object.com_offset" in msg
    err = _cli(tmp_path, capsys, "[object]\ncom_offset = [0.02, 0.0]\n[true_object]\n"
               "pressure_grid = [[1.0]]\n" + _LINE)
    assert "true_object.pressure_grid: " in err
    # an [object] error still names object
    assert _error(_data(obj={"com_offset": [0.2, 0.0]})).startswith("object.com_offset: ")


@pytest.mark.parametrize("section", ["object", "true_object"])
@pytest.mark.parametrize("off", [[0.15, -0.15], [0.15, 0.0], [0.0, -0.15], [-0.148, 0.0],
                                 [0.1, 0.1476]])
def test_corner_loads_need_the_centre_strictly_inside_the_footprint(tmp_path, capsys, section,
                                                                    off) -> None:
    """``pressure = "corners"`` with the centre of pressure on a corner put the whole weight on
    one point: zero breakaway torque, and the quasi-static plant crashed (exit 1). On the edge,
    and within 1 % of a side of it, it is refused at load naming the field and the region."""
    text = (f'[{section}]\npressure = "corners"\ncom_offset = [{off[0]}, {off[1]}]\n' + _LINE)
    err = _cli(tmp_path, capsys, text)
    assert f"{section}.com_offset: " in err and "not strictly inside the footprint" in err
    assert "|dx| <= 0.49 length and |dy| <= 0.49 width" in err


def test_corner_loads_just_inside_the_margin_are_accepted() -> None:
    sc = scenario_from_dict(_data(obj={"pressure": "corners", "com_offset": [0.147, -0.147]}))
    ls = LimitSurface.for_object(sc.object)
    assert ls.m_max > 0.02 * LimitSurface.for_support(0.3, 0.3, 2.0, 0.5, "corners").m_max
