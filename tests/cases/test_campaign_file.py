"""Campaign files: expansion into concrete cases, overrides, and refusals before any run."""
import pytest

from cases import CaseError
from cases.campaign import campaign_from_dict, load_campaign
from cases.seeds import ensemble_seeds, is_prime

pytestmark = pytest.mark.unit


def _mud_group(**extra):
    return {"name": "mud", "case": "mud_flume", "slopes_deg": [6.0, 12.0],
            "overrides": {"sph": {"particle_spacing_m": 0.005}}, **extra}


def test_slopes_factors_and_overrides_expand_one_case_each():
    campaign = campaign_from_dict({"name": "c", "group": [_mud_group(
        material_factors={"yield_stress_pa": [0.8, 1.0, 1.2]},
        material_factor_slopes_deg=[12.0])]})
    ids = [c.case_id for c in campaign.cases]
    # factor 1.0 is the base case itself; factors only at the slope asked
    assert ids == ["mud_6deg", "mud_12deg", "mud_12deg_yield_stress_pa_x0p8",
                   "mud_12deg_yield_stress_pa_x1p2"]
    by_id = {c.case_id: c for c in campaign.cases}
    assert by_id["mud_6deg"].case.scene.slope_deg == 6.0
    assert by_id["mud_6deg"].case.sph.particle_spacing == 0.005
    base = by_id["mud_12deg"].case.material.yield_stress
    assert by_id["mud_12deg_yield_stress_pa_x1p2"].case.material.yield_stress == \
        pytest.approx(1.2 * base, rel=1e-12)
    assert by_id["mud_12deg_yield_stress_pa_x0p8"].material_factor == ("yield_stress_pa", 0.8)


def test_grain_seeds_are_distinct_primes_above_the_case_seed():
    campaign = campaign_from_dict({"name": "c", "group": [
        {"name": "grain", "case": "grain_flume", "slopes_deg": [24.0], "seeds": 3}]})
    seeds = [c.case.dem.seed for c in campaign.cases]
    assert [c.ensemble_member for c in campaign.cases] == [1, 2, 3]
    assert len(set(seeds)) == 3 and all(is_prime(s) and s > 10000 for s in seeds)
    assert seeds == ensemble_seeds(seeds[0], 3)  # members a stride apart: disjoint deck seeds


def test_mud_seeds_are_realization_seeds_of_one_case():
    campaign = campaign_from_dict({"name": "c", "group": [_mud_group(seeds=3)]})
    by_slope = {}
    for c in campaign.cases:
        by_slope.setdefault(c.case.scene.slope_deg, []).append(c)
    for members in by_slope.values():
        seeds = [c.case.sph.realization_seed for c in members]
        assert [c.ensemble_member for c in members] == [1, 2, 3]
        assert seeds == ensemble_seeds(seeds[0], 3) and len(set(seeds)) == 3
        # nothing else differs between the members
        assert len({c.case.with_sph(realization_seed=None).replace(name="member")
                    for c in members}) == 1


def _grain_range_group(low, high, **extra):
    material = {"campaign_slope_min_deg": low, "campaign_slope_max_deg": high}
    return {"name": "grain", "case": "grain_avalanche_2d",
            "overrides": {"material": material}, **extra}


def test_calibrated_slopes_spread_over_the_stored_range_both_ends_included():
    campaign = campaign_from_dict({"name": "c", "group": [
        _grain_range_group(18.0, 26.0, calibrated_slopes=5)]})
    assert [c.case.scene.slope_deg for c in campaign.cases] == [18.0, 20.0, 22.0, 24.0, 26.0]
    assert [c.case_id for c in campaign.cases][1] == "grain_20deg"
    middle = campaign_from_dict({"name": "c", "group": [
        _grain_range_group(18.0, 26.0, calibrated_slopes=1)]})
    assert [c.case.scene.slope_deg for c in middle.cases] == [22.0]


def test_the_study_campaigns_grain_slopes_follow_its_cases_calibration():
    from cases.case import load_case

    material = load_case("grain_avalanche_2d").material
    slopes = sorted({c.case.scene.slope_deg for c in load_campaign("study").cases
                     if c.case.solver == "dem"})
    assert len(slopes) == 9
    assert slopes[0] == pytest.approx(material.campaign_slope_min_deg, abs=0.005)
    assert slopes[-1] == pytest.approx(material.campaign_slope_max_deg, abs=0.005)
    steps = [b - a for a, b in zip(slopes, slopes[1:])]
    assert max(steps) - min(steps) < 0.02  # even, to the 0.01 deg rounding
    # the calibration's theta_min lies below the range (the source's 16 deg maps above it)
    assert slopes[0] > material.friction_angle_min_deg


@pytest.mark.parametrize("group, message", [
    (_grain_range_group(18.0, 26.0, calibrated_slopes=3, slopes_deg=[20.0]),
     "slopes_deg and calibrated_slopes both given"),
    (_grain_range_group(18.0, 26.0, calibrated_slopes=0), "calibrated_slopes = 0"),
    (_mud_group(slopes_deg=None) | {"calibrated_slopes": 3}, "slopes_deg and calibrated"),
    ({"name": "mud", "case": "mud_flume", "calibrated_slopes": 3},
     "no calibrated slope range"),
    (_grain_range_group(26.0, 18.0, calibrated_slopes=3), "campaign_slope_max_deg = 18.0"),
    ({"name": "grain", "case": "grain_avalanche_2d", "calibrated_slopes": 3,
      "overrides": {"material": {"campaign_slope_max_deg": None}}}, "campaign_slope"),
])
def test_bad_calibrated_slopes_are_refused_naming_the_field(group, message):
    with pytest.raises(CaseError) as err:
        campaign_from_dict({"name": "c", "group": [group]})
    assert message in str(err.value)


@pytest.mark.parametrize("group, message", [
    (_mud_group(slopes_deg=[75.0]), "slopes_deg: value 75.0 out of range"),
    (_mud_group(seeds=0), "seeds"),
    (_mud_group(material_factors={"friction": [0.9]}), "material_factors.friction: not a "
     "parameter"),
    (_mud_group(material_factors={"yield_stress_pa": [0.0]}), "out of range"),
    (_mud_group(overrides={"sph": {"particle_spacing_m": -1.0}}), "particle_spacing_m = -1.0"),
    (_mud_group(overrides={"scene": {"colour": 1}}), "colour"),
    (_mud_group(wibble=1), "unknown key(s) wibble"),
    ({"name": "x", "case": "no_such_case"}, "no such case file"),
    ({"name": "x", "case": "film_hb"}, "not a flume case"),
])
def test_bad_campaign_fields_are_refused_naming_them(group, message):
    with pytest.raises(CaseError, match=None) as err:
        campaign_from_dict({"name": "c", "group": [group]})
    assert message in str(err.value)


def test_repeated_case_ids_are_refused():
    with pytest.raises(CaseError, match="repeated"):
        campaign_from_dict({"name": "c", "group": [_mud_group(), _mud_group()]})


@pytest.mark.parametrize("name", ["quick", "study"])
def test_shipped_campaigns_load(name):
    campaign = load_campaign(name)
    materials = {c.case.solver for c in campaign.cases}
    assert materials == {"sph", "dem"}
    assert len(campaign.cases) >= 6


def test_a_groups_overrides_over_its_case_give_the_campaigns_case():
    from cases.campaign import case_with_overrides, group_overrides, shipped_campaign_path
    from cases.case import read_toml_file

    groups = read_toml_file(shipped_campaign_path("quick"))["group"]
    case_of = {g["name"]: g["case"] for g in groups}
    for entry in load_campaign("quick").cases:
        rebuilt = case_with_overrides(case_of[entry.group], group_overrides("quick", entry.group))
        rebuilt = rebuilt.with_scene(slope_deg=entry.case.scene.slope_deg)
        assert rebuilt.replace(name=entry.case.name) == entry.case


def test_overrides_apply_in_turn_and_an_unknown_group_is_refused():
    from cases.campaign import case_with_overrides, group_overrides

    case = case_with_overrides("grain_flume", {"dem": {"ranks": 1, "slab_width_m": 0.004}},
                               {"dem": {"slab_width_m": 0.003}})
    assert (case.dem.ranks, case.dem.slab_width) == (1, 0.003)
    with pytest.raises(CaseError, match="no group 'nope'"):
        group_overrides("quick", "nope")
