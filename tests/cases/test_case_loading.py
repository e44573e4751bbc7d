"""The case schema: shipped cases load and round-trip; bad input fails naming key,
value and what is allowed (cases.case, cases.fields, cases.scenes)."""
import re
from pathlib import Path

import pytest

import cases
from cases import CaseError, Flume, Tank, load_case, loads_case, shipped_case_path

pytestmark = pytest.mark.unit

SHIPPED = sorted(p.stem for p in (Path(cases.__file__).parent / "files").glob("*.toml"))

FLUID_CASE = """
name = "t"
[material]
kind = "fluid"
density_kg_m3 = 1000.0
consistency_pa_sn = 3.6
yield_stress_pa = 4.9
flow_index = 0.42
[scene]
kind = "periodic-channel"
slope_deg = 5.0
length_m = 0.025
fluid_depth_m = 0.0325
[sph]
particle_spacing_m = 0.00125
[run]
end_time_s = 1.0
"""

FLUME_SCENE = dict(slope_deg=24.0, reservoir_length=0.1, reservoir_depth=0.07,
                   reservoir_wall_height=0.1, gate_opening=0.035, gate_wall_thickness=0.005,
                   obstacle_position=1.7, obstacle_thickness=0.005)


def replace_line(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def test_the_shipped_cases_are_there():
    # the three of the issue at least; new ones are picked up by the glob
    assert {"film_hb", "film_newtonian", "grain_flume"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_case_loads_and_round_trips(name):
    case = load_case(name)
    assert case.name == name
    assert case.solver in ("sph", "dem")
    again = loads_case(case.to_toml())
    assert again == case
    assert again.to_toml() == case.to_toml()  # a fixed point of the text, too
    # by path and with the suffix give the same case
    assert load_case(shipped_case_path(name)) == case
    assert load_case(name + ".toml") == case


def test_round_trip_keeps_values_and_defaults():
    case = load_case("film_hb")
    assert case.material.yield_stress == 4.9 and case.material.flow_index == 0.42
    assert case.scene.slope_deg == 5.0 and case.scene.fluid_depth == 0.0325
    assert case.sph.particle_spacing == 0.00125
    assert case.sph.smoothing_ratio == 1.2  # physics.md's h_s = 1.2 delta, the default
    assert case.sph.sound_speed is None  # optional: absent from the file, derived later
    changed = case.with_scene(slope_deg=7.0).with_sph(sound_speed=150.0)
    again = loads_case(changed.to_toml())
    assert again == changed and again.scene.slope_deg == 7.0 and again.sph.sound_speed == 150.0
    assert again != case


def test_grain_case_has_dem_and_no_sph():
    case = load_case("grain_flume")
    assert case.solver == "dem" and case.sph is None and case.dem is not None
    assert isinstance(case.scene, Flume) and case.scene.obstacle_height is None


def test_unknown_file_is_refused():
    with pytest.raises(CaseError, match="not found"):
        load_case("no_such_case_file")


def test_invalid_toml_is_refused():
    with pytest.raises(CaseError, match="not valid TOML"):
        loads_case("name = \n[material")


@pytest.mark.parametrize("table,line", [("scene", "slope_deg = 5.0"),
                                        ("sph", "particle_spacing_m = 0.00125"),
                                        ("material", "flow_index = 0.42"),
                                        ("run", "end_time_s = 1.0")])
def test_unknown_key_names_the_key_and_the_allowed_keys(table, line):
    text = replace_line(FLUID_CASE, line, line + "\nbogus_key_m = 1.0")
    with pytest.raises(CaseError) as info:
        loads_case(text)
    message = str(info.value)
    assert "bogus_key_m" in message and message.startswith(table)
    allowed = message.split("allowed:")[1]
    # every real key of that table is listed
    real_keys = re.findall(r"^(\w+) =", FLUID_CASE.split(f"[{table}]")[1].split("[")[0], re.M)
    for key in real_keys:
        if key != "kind":
            assert key in allowed, (key, message)


def test_unknown_top_level_key():
    with pytest.raises(CaseError) as info:
        loads_case('colour = "red"\n' + FLUID_CASE)
    assert "colour" in str(info.value) and "material" in str(info.value).split("allowed:")[1]


@pytest.mark.parametrize("old,new,key,value,allowed", [
    ("slope_deg = 5.0", "slope_deg = 95", "scene.slope_deg", "95", [">= -45", "<= 45", "deg"]),
    ("fluid_depth_m = 0.0325", "fluid_depth_m = 0.0", "scene.fluid_depth_m", "0.0",
     ["> 0", "<= 2", "m"]),
    ("density_kg_m3 = 1000.0", "density_kg_m3 = 0.5", "material.density_kg_m3", "0.5",
     [">= 1", "kg/m3"]),
    ("flow_index = 0.42", "flow_index = 3.0", "material.flow_index", "3.0", ["<= 2"]),
    ("particle_spacing_m = 0.00125", "particle_spacing_m = 2.0", "sph.particle_spacing_m",
     "2.0", ["<= 1", "m"]),
    ("end_time_s = 1.0", "end_time_s = -1.0", "run.end_time_s", "-1.0", ["> 0", "s"]),
    ("particle_spacing_m = 0.00125", 'particle_spacing_m = 0.00125\ndensity_filter = "box"',
     "sph.density_filter", "'box'", ["'shepard'", "'mean'", "'none'"]),
    ("end_time_s = 1.0", "end_time_s = nan", "run.end_time_s", "nan", ["not finite"]),
])
def test_out_of_range_value_names_key_value_and_range(old, new, key, value, allowed):
    with pytest.raises(CaseError) as info:
        loads_case(replace_line(FLUID_CASE, old, new))
    message = str(info.value)
    assert message.startswith(f"{key} = {value}"), message
    for part in allowed:
        assert part in message, (part, message)


def test_out_of_range_in_a_file_names_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(replace_line(FLUID_CASE, "slope_deg = 5.0", "slope_deg = 95"))
    with pytest.raises(CaseError) as info:
        load_case(path)
    assert str(path) in str(info.value) and "scene.slope_deg = 95" in str(info.value)


def test_values_built_in_code_are_checked_too():
    case = load_case("film_hb")
    with pytest.raises(CaseError, match=r"scene\.slope_deg = 95"):
        case.with_scene(slope_deg=95.0)
    with pytest.raises(CaseError, match=r"sph\.particle_spacing_m = -1"):
        case.with_sph(particle_spacing=-1.0)


@pytest.mark.parametrize("old,key", [("density_kg_m3 = 1000.0\n", "material.density_kg_m3"),
                                     ("length_m = 0.025\n", "scene.length_m"),
                                     ("particle_spacing_m = 0.00125\n", "sph.particle_spacing_m"),
                                     ("end_time_s = 1.0\n", "run.end_time_s")])
def test_missing_required_key(old, key):
    with pytest.raises(CaseError) as info:
        loads_case(replace_line(FLUID_CASE, old, ""))
    assert str(info.value).startswith(f"{key}: missing"), str(info.value)
    assert "allowed:" in str(info.value)


@pytest.mark.parametrize("table", ["material", "scene", "run"])
def test_missing_required_table(table):
    head, rest = FLUID_CASE.split(f"[{table}]")
    body_end = rest.find("[")
    text = head + (rest[body_end:] if body_end >= 0 else "")
    with pytest.raises(CaseError, match=f"^{table}: missing"):
        loads_case(text)


def test_fluid_without_sph_table_is_refused():
    text = FLUID_CASE.replace("[sph]\nparticle_spacing_m = 0.00125\n", "")
    with pytest.raises(CaseError, match=r"^sph: missing"):
        loads_case(text)


@pytest.mark.parametrize("kind", ["slurry", None])
def test_wrong_material_kind(kind):
    line = 'kind = "fluid"'
    text = replace_line(FLUID_CASE, line, f'kind = "{kind}"' if kind else "")
    with pytest.raises(CaseError) as info:
        loads_case(text)
    message = str(info.value)
    assert message.startswith(f"material.kind = {kind!r}: not allowed")
    assert "'fluid'" in message and "'grain'" in message


def test_grain_keys_in_a_fluid_material_are_unknown():
    text = replace_line(FLUID_CASE, "flow_index = 0.42", "flow_index = 0.42\nfriction = 0.5")
    with pytest.raises(CaseError, match=r"^material: unknown key\(s\) friction; allowed:"):
        loads_case(text)


def test_wrong_scene_kind():
    text = replace_line(FLUID_CASE, 'kind = "periodic-channel"', 'kind = "bathtub"')
    with pytest.raises(CaseError) as info:
        loads_case(text)
    for kind in ("'periodic-channel'", "'tank'", "'flume'"):
        assert kind in str(info.value)


def test_flume_obstacle_upstream_of_the_gate_wall_is_refused():
    Flume(**FLUME_SCENE)  # the valid one
    # the gate wall's downstream face is at 0.1 + 0.005 = 0.105 m
    for position in (0.05, 0.105):
        with pytest.raises(CaseError) as info:
            Flume(**{**FLUME_SCENE, "obstacle_position": position})
        message = str(info.value)
        assert message.startswith(f"scene.obstacle_position_m = {position!r}")
        assert "0.105" in message
    Flume(**{**FLUME_SCENE, "obstacle_position": 0.106})  # just downstream: fine


def test_flume_inflow_without_discharge_is_refused():
    with pytest.raises(CaseError, match=r"scene\.inflow_discharge_m2_s: missing"):
        Flume(**FLUME_SCENE, reservoir_mode="inflow")
    scene = Flume(**FLUME_SCENE, reservoir_mode="inflow", inflow_discharge=0.01)
    # inflow: no reservoir block; only the buffer under the gate wall, initially full
    assert [b.name for b in scene.fluid_blocks()] == ["inflow-buffer"]
    assert scene.fluid_blocks()[0].shape == scene.inflow_buffer()


def test_flume_checks_from_toml():
    text = load_case("grain_flume").to_toml()
    text = replace_line(text, 'reservoir_mode = "constant-head"', 'reservoir_mode = "inflow"')
    with pytest.raises(CaseError, match="inflow_discharge_m2_s"):
        loads_case(text)
    text = replace_line(load_case("grain_flume").to_toml(), "obstacle_position_m = 1.7",
                        "obstacle_position_m = 0.08")
    with pytest.raises(CaseError, match="obstacle_position_m = 0.08"):
        loads_case(text)


def test_flume_other_cross_checks():
    with pytest.raises(CaseError, match="reservoir_depth_m"):
        Flume(**{**FLUME_SCENE, "reservoir_depth": 0.2})  # deeper than its walls
    with pytest.raises(CaseError, match="gate_opening_m"):
        Flume(**{**FLUME_SCENE, "gate_opening": 0.1})  # no wall above the opening


def test_tank_column_wider_than_the_tank_is_refused(tank_case):
    tank_case(0.1, 0.005, width=0.3, column_width=0.3, height=0.2)  # as wide: fine
    with pytest.raises(CaseError) as info:
        tank_case(0.1, 0.005, width=0.3, column_width=0.31, height=0.2)
    message = str(info.value)
    assert message.startswith("scene.column_width_m = 0.31") and "scene.width_m = 0.3" in message
    with pytest.raises(CaseError, match="column_height_m"):
        Tank(width=1.0, height=0.2, column_width=0.5, column_height=0.25)


def test_text_for_a_number_is_refused():
    text = replace_line(FLUID_CASE, "density_kg_m3 = 1000.0", 'density_kg_m3 = "1000"')
    with pytest.raises(CaseError, match="material.density_kg_m3"):
        loads_case(text)


def test_boolean_for_a_number_is_refused():
    text = replace_line(FLUID_CASE, "density_kg_m3 = 1000.0", "density_kg_m3 = true")
    with pytest.raises(CaseError, match="material.density_kg_m3"):
        loads_case(text)


def test_fractional_count_is_refused():
    text = replace_line(FLUID_CASE, "particle_spacing_m = 0.00125",
                        "particle_spacing_m = 0.00125\ndensity_filter_period_steps = 20.5")
    with pytest.raises(CaseError, match="density_filter_period_steps"):
        loads_case(text)


def test_grain_dimension_option_round_trips_and_refuses_a_slab_width_in_2d():
    import dataclasses

    case = load_case("grain_flume")
    assert case.dem.dimension == 3 and case.dem.slab_width == 0.01
    text = case.to_toml().replace("dimension = 3", "dimension = 2")
    with pytest.raises(CaseError) as error:
        loads_case(text)
    assert "dem.slab_width_m = 0.01: not allowed with dem.dimension = 2" in str(error.value)
    assert "allowed: leave dem.slab_width_m out" in str(error.value)
    plane = loads_case("\n".join(line for line in text.splitlines()
                                 if not line.startswith("slab_width_m")))
    assert plane.dem.dimension == 2 and plane.dem.slab_width is None
    assert loads_case(plane.to_toml()) == plane
    # a 3D case that leaves the width out gets the default slab
    assert dataclasses.replace(plane.dem, dimension=3).slab_width == 0.01
    with pytest.raises(CaseError, match=r"dem.dimension = 4: not allowed; allowed: one of 2, 3"):
        loads_case(text.replace("dimension = 2", "dimension = 4"))


def test_grains_are_2d_unless_the_case_asks_for_the_slab():
    """dem.dimension left out: the study's 2D model, or the slab when a slab width is given
    (a case written before the 2D model); given, it is kept either way."""
    text = load_case("grain_flume").to_toml()
    without = "\n".join(line for line in text.splitlines() if not line.startswith("dimension"))
    assert loads_case(without).dem.dimension == 3  # the width says slab
    bare = "\n".join(line for line in without.splitlines()
                     if not line.startswith("slab_width_m"))
    plane = loads_case(bare)
    assert plane.dem.dimension == 2 and plane.dem.slab_width is None
    assert loads_case(plane.to_toml()) == plane  # written out with its dimension
    assert "dimension = 2" in plane.to_toml()
    assert load_case("grain_avalanche_2d").dem.dimension == 2


def test_a_calibration_update_leaves_a_grain_run_the_same_run():
    import dataclasses

    from cases.case import same_run_inputs

    case = load_case("grain_avalanche_2d")
    recalibrated = case.replace(material=dataclasses.replace(
        case.material, h_stop_angle_1_deg=10.0, friction_angle_min_deg=15.0))
    assert recalibrated != case and same_run_inputs(case, recalibrated)
    stiffer = case.replace(material=dataclasses.replace(case.material, normal_stiffness=2e4))
    assert not same_run_inputs(case, stiffer)
    assert not same_run_inputs(case, case.with_scene(slope_deg=20.0))
    mud = load_case("mud_flume")
    assert same_run_inputs(mud, mud) and not same_run_inputs(mud, mud.with_sph(
        particle_spacing=0.004))
