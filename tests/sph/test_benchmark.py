"""The SPH benchmark runs the step it times (its phase calls follow the kernels'
signatures) and reports a rate that adds up with its phase split."""
import pytest

from sph.benchmark import run_benchmark

pytestmark = pytest.mark.e2e


def test_benchmark_times_every_phase_of_the_step():
    summary = run_benchmark(3000, 5, measure_memory=False)
    assert summary["particle_steps_per_s"] > 0
    # the rate is the median of the timed stretches, which together are the whole run
    assert 0.0 <= summary["share_at_viscosity_max"] <= 1.0
    blocks = summary["particle_steps_per_s_blocks"]
    assert len(blocks) == 5
    assert min(blocks) <= summary["particle_steps_per_s"] <= max(blocks)
    assert min(blocks) <= summary["particle_steps_per_s_whole_run"] <= max(blocks)
    assert summary["particle_steps_per_s_whole_run"] == pytest.approx(
        summary["particles"] * summary["steps"] / summary["wall_time_s"], rel=1e-12)
    phases = [summary[f"seconds_per_step_{name}"] for name in
              ("neighbour_search", "strain_rate", "forces", "integration")]
    assert all(seconds > 0 for seconds in phases)
    # the phases are the step's parts: together within a factor 3 of the step
    assert sum(phases) < 3 * summary["seconds_per_step"]
