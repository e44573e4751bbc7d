"""The shipped 2D avalanche (grain_avalanche_2d), the quick campaign's 2D grain group, the
bench's deck variants and its full-pair estimate: pure functions, no LIGGGHTS run."""
import math
import re

import pytest

import cases
from cases.campaign import load_campaign
from comparison.runs.bench_grain import (FULL_PAIR_CASE, GOAL_PLAIN_ATOM_STEPS_PER_S,
                                         full_pair_estimate, plane_bench_case)
from dem_bridge import plane
from dem_bridge.contact import time_step
from dem_bridge.deck import FlowFiles, flow_deck
from dem_bridge.flume import settle_inputs

pytestmark = pytest.mark.unit


def test_shipped_avalanche_is_the_studys_2d_set_up():
    case = cases.load_case("grain_avalanche_2d")
    d = case.material.mean_diameter
    assert case.dem.dimension == 2 and case.dem.slab_width is None
    assert d == 0.001 and case.material.polydispersity == 0.1
    assert case.material.particle_density == 2450.0
    assert case.material.normal_stiffness == 1.0e4
    assert case.material.tangential_stiffness == 0.5 * case.material.normal_stiffness
    assert case.material.friction == 0.5 and case.material.restitution == 0.5
    assert case.scene.gate_opening == pytest.approx(35 * d)
    assert case.scene.reservoir_mode == "finite"
    assert abs(plane.fill_count(case) - 18000) < 200
    # the wall 347 d past the gate's downstream face (the shortest chute, see the case file)
    assert (case.scene.obstacle_position - case.scene.gate_x_downstream) / d == pytest.approx(347)


def test_shipped_avalanche_builds_its_decks():
    case = cases.load_case("grain_avalanche_2d")
    deck, include = settle_inputs(case)
    assert include.count("create_atoms") == plane.fill_count(case) + 100  # + reservoir bed
    walled = case.with_scene(obstacle_height=0.03)
    text = flow_deck(walled, 0, FlowFiles())
    assert "compute obstacle_force obstacle reduce sum fx fy fz" in text
    assert re.findall(r"^run (\d+)$", text, flags=re.M)[-1] == \
        str(math.ceil(case.run.end_time / time_step(case.material, case.dem) - 1e-9))
    assert "fix gravity mobile gravity 9.81 vector 0.406736643 0 -0.913545458" in text


def test_quick_grain_group_is_2d_with_three_slopes_from_theta_min_plus_4_to_plus_12():
    campaign = load_campaign("cases/campaigns/quick.toml")
    grains = [c for c in campaign.cases if c.group == "grain"]
    assert len(grains) == 3
    # the 2D grains' own calibration, the one the group's case carries
    theta_min = cases.load_case("grain_avalanche_2d").material.friction_angle_min_deg
    assert all(c.case.material.friction_angle_min_deg == theta_min for c in grains)
    slopes = sorted(c.case.scene.slope_deg for c in grains)
    assert slopes[0] - theta_min == pytest.approx(4.0, abs=0.5)
    assert slopes[-1] - theta_min == pytest.approx(12.0, abs=0.5)
    for c in grains:
        d = c.case.material.mean_diameter
        assert c.case.dem.dimension == 2
        assert c.case.scene.gate_opening >= 8 * d  # a flow at least 8 d deep can pass


def test_deck_variants_change_one_thing_each_and_keep_run_0():
    case = plane_bench_case(cases.load_case(FULL_PAIR_CASE), 0.02)
    deck = flow_deck(case, 0, FlowFiles())
    variants = plane.deck_variants(deck, case, 1234)
    assert variants["shipped"][1].count("\nrun 0\n") == 1
    for name, (_, text) in variants.items():
        assert re.findall(r"^run (\d+)$", text, flags=re.M) == ["0", "1234"], name
    assert "obstacle_force" not in variants["no_obstacle_force"][1]
    assert "fix floor" not in variants["no_floor"][1]
    assert "neigh_modify exclude" not in variants["no_exclude"][1]
    assert "neighbor 0.0001 bin" in variants["skin_0.1d"][1]
    assert "binsize" in variants["bin_2_cutoff"][1]
    bare = variants["bare"][1]
    for gone in ("wall/gran", "ave/time", "\ndump ", "neigh_modify exclude"):
        assert gone not in bare
    assert "fix gravity mobile" in bare and "nve/sphere" in bare


def test_full_pair_estimate_counts_the_full_case():
    rate = 5.0e6
    estimate = full_pair_estimate(rate)
    case = cases.load_case(FULL_PAIR_CASE)
    dt = time_step(case.material, case.dem)
    assert estimate["full_steps"] == math.ceil(case.run.end_time / dt)
    assert estimate["full_mobile_grains"] == plane.fill_count(case)
    # bed to the chute end, gate block, wall: about a thousand fixed grains
    assert 500 < estimate["full_atoms"] - estimate["full_mobile_grains"] < 3000
    assert estimate["estimated_pair_s"] == pytest.approx(
        estimate["estimated_undisturbed_run_s"] + estimate["estimated_obstacle_run_s"])
    assert estimate["estimated_pair_s"] == pytest.approx(
        2 * estimate["full_atoms"] * estimate["full_steps"] / rate, rel=0.05)
    assert GOAL_PLAIN_ATOM_STEPS_PER_S == 7.0e6


def test_plain_warmup_is_the_lattices_fall_time():
    case = cases.load_case(FULL_PAIR_CASE)
    dt = time_step(case.material, case.dem)
    assert plane.plain_warmup_steps(case, 0.01) == math.ceil(1.5 * math.sqrt(0.02 / 9.81) / dt)
    deck, _ = plane.plain_plane_deck(case, 600, 24.0, 100, None, length_diameters=50)
    runs = re.findall(r"^run (\d+)$", deck, flags=re.M)
    assert int(runs[0]) > 10000 and runs[1] == "100"
