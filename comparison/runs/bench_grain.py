"""`flume bench grain`: cost of the grain flume, measured on a short window and extrapolated.

A full default run (cases/files/grain_flume.toml: 76,857 grains settled in the
reservoir, 1,700 d of chute, 4 s of flow at dt = 9e-7 s) takes about a day,
so the bench runs the same material, time step, slab width on a
smaller scene (BENCH_SCENE: a 15 d x 15 d reservoir, a 10 d gate, about 150 d
of chute; 1,700 grains, affordable on a shared core) through
the same code path as `flume run` (dem_bridge.flume.run_grain_flume, then
comparison.runs.grain_records.write_common_records), for `window_s` of flow after
the (cached) settle, and measures:

- atom_steps_per_s: LIGGGHTS's own rate over the flow run's loops (steps x
  atoms, frozen bed grains included, as LIGGGHTS counts them, per loop second);
- bridge_overhead_fraction: the Python time outside LIGGGHTS (deck and mesh
  writing, reading the force file and the dumps, snapshots, the common sensor
  records) over the total wall time of the flow run and its records (the
  settle, cached once per reservoir, is left out of both);
- estimated_default_run_s: the wall time of one default flow run at that rate,
  atoms = the settled reservoir (the fill count) + the frozen bed (chute and
  reservoir) + the flowing layer in the chute, taken as the gate opening's
  thickness at the fill's volume fraction over the chute (an upper estimate:
  the layer thins downstream of the gate), steps = end_time / dt; plus the
  bridge's time at the measured seconds per dumped grain; and the pair (two
  flow runs) as estimated_default_pair_s; the same at the 1.3e7 atom-steps/s
  LIGGGHTS reaches alone on 2 free cores (estimated_default_run_s_at_reference_rate),
  since a shared machine measures less.

2D cases (dem.dimension = 2) take run_plane_benchmark instead: the bridge's deck on
BENCH_SCENE_2D (the quick campaign's 2D grain scene, with its wall: about 2,200 atoms)
and, in the same call, dem_bridge.plane's plain input (gravity, nve/sphere, a frozen
bed row, nothing else) of the same atom count, the same number of frozen grains and
the same dimension, each `repeats` times interleaved (the best of each is kept: the
machine is shared). atom_steps_per_s and plain_atom_steps_per_s are LIGGGHTS's loop
rates (wall), *_cpu the same over the LIGGGHTS process's CPU time (its setup
included), steadier on a loaded machine; ratio_to_plain is the deck's over the
plain's. estimated_pair_s is the full-size 24 deg 2D avalanche pair
(cases/files/grain_avalanche_2d.toml: its fill, bed, gate and wall grains, end_time /
dt steps, two runs from t = 0, since the grain flume has no restart from the
undisturbed state) at the measured deck rate, plus its settle;
estimated_pair_s_at_goal_machine scales it to a machine where the plain input runs
at GOAL_PLAIN_ATOM_STEPS_PER_S (the issue's time goals). fix_costs=True adds
fix_cost_table: the deck with one fix or setting removed or changed at a time, each
run `repeats` times from the same settled restart (dem_bridge.plane.deck_variants).
"""
import dataclasses
import math
import tempfile
import time
from pathlib import Path

from cases import CaseError, load_case
from comparison.runs.grain_records import write_common_records
from dem_bridge.contact import grain_volume, time_step
from dem_bridge.flume import run_grain_flume, settle_reservoir
from dem_bridge.geometry import fill_grain_count
from dem_bridge.width import flow_width
from dem_bridge import plane

BENCH_SCENE = {"reservoir_length": 0.015, "reservoir_depth": 0.015,
               "reservoir_wall_height": 0.03, "gate_opening": 0.01,
               "gate_wall_thickness": 0.003, "obstacle_position": 0.15,
               "bed_length_after_obstacle": 0.01}
BENCH_WINDOW_S = 0.03
REFERENCE_ATOM_STEPS_PER_S = 1.3e7  # LIGGGHTS alone, 2 ranks on 2 free cores (liggghts.md)
# The 2D bench scene: the quick campaign's grain group (cases/campaigns/quick.toml) at 24 deg.
BENCH_SCENE_2D = {"reservoir_length": 0.04, "reservoir_depth": 0.05,
                  "reservoir_wall_height": 0.06, "gate_opening": 0.018,
                  "gate_wall_thickness": 0.002, "obstacle_position": 0.102,
                  "obstacle_height": 0.012, "obstacle_thickness": 0.002,
                  "bed_length_after_obstacle": 0.01, "reservoir_mode": "finite",
                  "slope_deg": 24.0}
BENCH_WINDOW_2D_S = 0.02
FULL_PAIR_CASE = "grain_avalanche_2d"
FULL_PAIR_SLOPE_DEG = 24.0
GOAL_PLAIN_ATOM_STEPS_PER_S = 7.0e6  # the time goals hold where the plain input runs so


def default_run_atoms(case):
    """(mobile grains, frozen bed grains) of a default flow run of a grain case (estimate)."""

    d = case.material.mean_diameter
    scene, width = case.scene, flow_width(case)
    chute = scene.bed_end - scene.gate_x_downstream
    layer = (case.dem.fill_volume_fraction * scene.gate_opening * chute * width
             / grain_volume(d))
    bed = scene.bed_end / d * max(1, math.floor(width / d + 1e-9))
    return fill_grain_count(case) + layer, bed


def bench_case(case, window_s):
    """The bench scene of a grain case: BENCH_SCENE, no obstacle, window_s of flow,
    one snapshot at its end."""
    small = case.with_scene(obstacle_height=None, **BENCH_SCENE)
    return small.replace(name=f"{case.name}_bench",
                         run=dataclasses.replace(small.run, end_time=window_s,
                                                 snapshot_interval=window_s))


def run_grain_benchmark(case_name="grain_flume", window_s=None, ranks=1, out_dir=None,
                        cache_dir=None, repeats=2, fix_costs=False, echo=print):
    """Measure the bench window and estimate the default run; returns the summary dict.
    window_s [s]: None for BENCH_WINDOW_2D_S (2D, run_plane_benchmark) or BENCH_WINDOW_S."""

    case = load_case(case_name)
    if case.solver != "dem":
        raise ValueError(f"case {case_name!r}: material.kind = {case.material.kind!r}; the "
                         f"grain bench needs a grain case")
    if case.dem.dimension == 2:
        if int(ranks) != 1:
            # a 2D box has no width to split: its ranks cut it along the chute, which gave
            # no speed-up (session 20: 0.93 x on two ranks), and the plain input is one rank
            raise CaseError(f"--ranks {ranks}: the 2D grain bench runs the deck and the plain "
                            f"input on one rank each (ranks split a 2D box along the chute: "
                            f"a 2D run was 0.93 x as fast on two ranks as on one); allowed: "
                            f"--ranks 1, or run two cases side by side")
        return run_plane_benchmark(case, window_s or BENCH_WINDOW_2D_S, out_dir=out_dir,
                                   cache_dir=cache_dir, repeats=repeats, fix_costs=fix_costs,
                                   echo=echo)
    small = bench_case(case, window_s or BENCH_WINDOW_S)
    settle_start = time.perf_counter()
    settled = settle_reservoir(small, cache_dir=cache_dir)
    settle_wall = time.perf_counter() - settle_start
    with tempfile.TemporaryDirectory(prefix="flume_bench_grain_") as tmp:
        folder = Path(out_dir) if out_dir else Path(tmp) / "run"
        started = time.perf_counter()
        run = run_grain_flume(small, folder, ranks=ranks, cache_dir=cache_dir)
        write_common_records(small, run)
        total = time.perf_counter() - started
    record = run.record
    flow = record["flow"]
    liggghts = flow["wall_time_s"]
    overhead = total - liggghts
    dt = time_step(case.material, case.dem)
    rate = flow["atom_steps_per_second"]
    mobile, bed = default_run_atoms(case)
    steps = int(math.ceil(case.run.end_time / dt))
    liggghts_default = (mobile + bed) * steps / rate
    dumped = max(1, run.settled.grain_count) * max(1, len(run.dump_paths))
    dumps_default = int(case.run.end_time / case.run.snapshot_interval) \
        if case.run.snapshot_interval > 0 else 0
    overhead_default = overhead / dumped * mobile * dumps_default
    return {
        "case": case.name, "bench_scene": {k + "_m": v for k, v in BENCH_SCENE.items()},
        "window_s": window_s, "ranks": ranks, "time_step_s": dt,
        "bench_grains": run.settled.grain_count,
        "bench_atoms_mean": flow["atom_steps"] / max(1, record["flow_steps"]),
        "settle_from_cache": settled.from_cache, "settle_wall_time_s": settle_wall,
        "window_wall_time_s": total, "liggghts_wall_time_s": liggghts,
        "atom_steps_per_s": rate, "bridge_overhead_s": overhead,
        "bridge_overhead_fraction": overhead / total if total > 0 else float("nan"),
        "estimated_default_atoms": mobile + bed, "estimated_default_steps": steps,
        "estimated_default_run_s": liggghts_default + overhead_default,
        "estimated_default_pair_s": 2.0 * (liggghts_default + overhead_default),
        "estimated_default_run_s_at_reference_rate": (mobile + bed) * steps
        / REFERENCE_ATOM_STEPS_PER_S + overhead_default,
        "reference_atom_steps_per_s": REFERENCE_ATOM_STEPS_PER_S,
        "estimated_default_bridge_overhead_fraction":
            overhead_default / (liggghts_default + overhead_default),
        "dimension": case.dem.dimension,
        "estimate_basis": ("atoms = fill + frozen bed + gate-thick layer over the chute at the "
                           "fill fraction; steps = end_time / dt; LIGGGHTS at the measured "
                           "atom-steps/s; bridge at the measured seconds per dumped grain"),
    }


def _cpu_seconds_of_children():
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def plane_bench_case(case, window_s):
    """The 2D bench scene of a grain case: BENCH_SCENE_2D, window_s of flow, no snapshot
    but one at its end, one rank."""
    small = case.with_scene(**BENCH_SCENE_2D)
    return small.replace(name=f"{case.name}_bench_2d",
                         dem=dataclasses.replace(small.dem, ranks=1),
                         run=dataclasses.replace(small.run, end_time=window_s,
                                                 sample_interval=0.002,
                                                 snapshot_interval=window_s))


def full_pair_estimate(rate, settle_rate=None):
    """(estimate dict) of the full-size 2D avalanche pair (FULL_PAIR_CASE at
    FULL_PAIR_SLOPE_DEG) at `rate` atom-steps/s: atoms = the reservoir's grains + every
    fixed grain of the flow deck (bed, gate, and a wall of H = the gate opening, a
    generous h / 0.86), steps = end_time / dt, two flow runs from t = 0; the settle (its
    fall time plus 0.1 s of checks, at settle_rate, default rate) once."""
    case = load_case(FULL_PAIR_CASE).with_scene(slope_deg=FULL_PAIR_SLOPE_DEG)
    d = case.material.mean_diameter
    walled = case.with_scene(obstacle_height=case.scene.gate_opening)
    from dem_bridge.geometry import bed_split_x, flow_box

    mobile = plane.fill_count(case)
    bed = len(plane.plane_bed_positions(case.material, 0.0, flow_box(walled).x_hi, case.dem.seed))
    gate = len(plane.fixed_block_positions(plane.gate_block(walled), d))
    wall = len(plane.fixed_block_positions(plane.obstacle_block(walled), d))
    dt = time_step(case.material, case.dem)
    steps = int(math.ceil(case.run.end_time / dt))
    undisturbed = (mobile + bed + gate) * steps / rate
    obstacle = (mobile + bed + gate + wall) * steps / rate
    _, positions = plane.reservoir_packing(case)
    top = plane.packing_top(case.material, positions)
    settle_time = 1.5 * math.sqrt(2.0 * top / 9.81) + 0.1
    settle = (mobile + len(plane.plane_bed_positions(case.material, 0.0, bed_split_x(case),
                                                      case.dem.seed))) \
        * settle_time / dt / (settle_rate or rate)
    return {"full_case": case.name, "full_slope_deg": FULL_PAIR_SLOPE_DEG,
            "full_atoms": mobile + bed + gate + wall, "full_mobile_grains": mobile,
            "full_steps": steps, "full_time_step_s": dt, "full_end_time_s": case.run.end_time,
            "estimated_undisturbed_run_s": undisturbed, "estimated_obstacle_run_s": obstacle,
            "estimated_settle_s": settle, "estimated_pair_s": undisturbed + obstacle,
            "estimated_pair_with_settle_s": undisturbed + obstacle + settle}


def _timed(run_fn):
    cpu0 = _cpu_seconds_of_children()
    result = run_fn()
    return result, _cpu_seconds_of_children() - cpu0


def run_plane_benchmark(case, window_s=BENCH_WINDOW_2D_S, out_dir=None, cache_dir=None,
                        repeats=2, fix_costs=False, echo=print):
    """The 2D bench (module docstring): the deck and the plain input in one call."""
    small = plane_bench_case(case, window_s)
    settle_start = time.perf_counter()
    settled = settle_reservoir(small, cache_dir=cache_dir)
    settle_wall = time.perf_counter() - settle_start
    deck_rates, deck_cpu_rates, plain_rates, plain_cpu_rates = [], [], [], []
    with tempfile.TemporaryDirectory(prefix="flume_bench_grain_2d_") as tmp:
        tmp = Path(tmp)
        run = None
        for index in range(max(1, int(repeats))):
            folder = Path(out_dir) if (out_dir and index == 0) else tmp / f"run_{index}"
            started = time.perf_counter()
            this, cpu = _timed(lambda: run_grain_flume(small, folder, ranks=1,
                                                       cache_dir=cache_dir))
            write_common_records(small, this)
            total = time.perf_counter() - started
            flow = this.record["flow"]
            deck_rates.append(flow["atom_steps_per_second"])
            deck_cpu_rates.append(flow["atom_steps"] / cpu if cpu > 0 else float("nan"))
            atoms = _flow_atoms(this)
            if run is None:
                run, first_total, first_flow, first_atoms = this, total, flow, atoms
            fixed = atoms - settled.grain_count
            (plain_rate, plain_run), plain_cpu = _timed(lambda: plane.run_plain_plane(
                small, atoms, tmp / f"plain_{index}", slope_deg=small.scene.slope_deg,
                steps=this.record["flow_steps"], warmup_steps=None,
                length_diameters=max(1, fixed)))
            plain_rates.append(plain_rate)
            plain_cpu_rates.append(plain_run.atom_steps / plain_cpu if plain_cpu > 0
                                   else float("nan"))
            echo(f"repeat {index + 1}: deck {deck_rates[-1]:.3e} atom-steps/s "
                 f"({deck_cpu_rates[-1]:.3e} per CPU s), plain {plain_rates[-1]:.3e} "
                 f"({plain_cpu_rates[-1]:.3e} per CPU s)")
        table = None
        if fix_costs:
            table = fix_cost_table(small, run, tmp / "variants", repeats=repeats, echo=echo)
    rate, plain_rate = max(deck_rates), max(plain_rates)
    cpu_rate, plain_cpu_rate = max(deck_cpu_rates), max(plain_cpu_rates)
    overhead = first_total - first_flow["wall_time_s"]
    estimate = full_pair_estimate(rate)
    scale = plain_rate / GOAL_PLAIN_ATOM_STEPS_PER_S
    summary = {
        "case": case.name, "dimension": 2, "bench_scene": {k: v for k, v in BENCH_SCENE_2D.items()},
        "window_s": window_s, "ranks": 1, "repeats": int(repeats),
        "time_step_s": time_step(case.material, case.dem),
        "bench_grains": settled.grain_count, "atoms": first_atoms,
        "fixed_atoms": first_atoms - settled.grain_count,
        "settle_from_cache": settled.from_cache, "settle_wall_time_s": settle_wall,
        "window_wall_time_s": first_total, "liggghts_wall_time_s": first_flow["wall_time_s"],
        "atom_steps_per_s": rate, "plain_atom_steps_per_s": plain_rate,
        "ratio_to_plain": rate / plain_rate,
        "atom_steps_per_cpu_s": cpu_rate, "plain_atom_steps_per_cpu_s": plain_cpu_rate,
        "ratio_to_plain_cpu": cpu_rate / plain_cpu_rate,
        "deck_rates": deck_rates, "plain_rates": plain_rates,
        "bridge_overhead_s": overhead,
        "bridge_overhead_fraction": overhead / first_total if first_total > 0 else float("nan"),
        **estimate,
        "goal_plain_atom_steps_per_s": GOAL_PLAIN_ATOM_STEPS_PER_S,
        "estimated_pair_s_at_goal_machine": estimate["estimated_pair_s"] * scale,
        "estimate_basis": ("full-size 2D avalanche pair: fill + bed + gate + wall grains x "
                           "end_time / dt, undisturbed and obstacle run both from t = 0, at "
                           "the measured deck rate (best of the repeats); at the goal machine: "
                           "times the measured plain rate / 7e6"),
    }
    if table is not None:
        summary["fix_cost_table"] = table
    echo(f"deck {rate:.3e} atom-steps/s, plain {plain_rate:.3e}, ratio {rate / plain_rate:.3f} "
         f"(CPU time: {cpu_rate / plain_cpu_rate:.3f}); full 24 deg 2D avalanche pair "
         f"{estimate['estimated_pair_s'] / 3600:.2f} h here, "
         f"{summary['estimated_pair_s_at_goal_machine'] / 3600:.2f} h at plain 7e6")
    return summary


def _flow_atoms(run):
    """Atoms of the flow run's last loop (mobile and fixed), from its LIGGGHTS log."""
    from dem_bridge.runner import parse_loops

    loops = parse_loops(run.flow_log.read_text(errors="replace"))
    return loops[-1].atoms


def fix_cost_table(case, run, folder, repeats=2, steps=None, echo=print):
    """Rows {variant, change, atom_steps_per_s, atom_steps_per_cpu_s, us_per_step,
    us_per_step_cpu, cost_us_per_step_cpu} of the bench deck's variants
    (dem_bridge.plane.deck_variants) from the same settled restart, each the best of
    `repeats` interleaved runs; cost: the shipped deck's CPU microseconds per step minus
    the variant's (what the removed piece costs; negative: the change is slower)."""
    from dem_bridge.runner import run_liggghts

    work = run.results.path / "liggghts"
    deck = (work / "in.flow").read_text()
    steps = steps or run.record["flow_steps"]
    variants = plane.deck_variants(deck, case, steps)
    best = {}
    for _ in range(max(1, int(repeats))):
        for name, (change, text) in variants.items():
            target = Path(folder) / name / "liggghts"
            if target.parent.exists():
                import shutil

                shutil.rmtree(target.parent)
            (target.parent / "dumps" / "vtk").mkdir(parents=True)
            target.mkdir()
            (target / "settled.restart").symlink_to((work / "settled.restart").resolve())
            (target / "bed_chute.lmp").write_text((work / "bed_chute.lmp").read_text())
            (target / "in.flow").write_text(text)
            result, cpu = _timed(lambda: run_liggghts("in.flow", target))
            loop = result.loops[-1]
            wall_rate = loop.steps * loop.atoms / loop.seconds
            cpu_rate = loop.steps * loop.atoms / cpu
            old = best.get(name)
            best[name] = {"variant": name, "change": change, "atoms": loop.atoms,
                          "steps": loop.steps,
                          "atom_steps_per_s": max(wall_rate, old["atom_steps_per_s"] if old else 0),
                          "atom_steps_per_cpu_s": max(cpu_rate,
                                                      old["atom_steps_per_cpu_s"] if old else 0)}
    rows = []
    base = best["shipped"]
    for name, row in best.items():
        row["us_per_step"] = 1e6 * row["atoms"] / row["atom_steps_per_s"]
        row["us_per_step_cpu"] = 1e6 * row["atoms"] / row["atom_steps_per_cpu_s"]
        row["cost_us_per_step_cpu"] = (1e6 * base["atoms"] / base["atom_steps_per_cpu_s"]
                                       - row["us_per_step_cpu"])
        rows.append(row)
        echo(f"{name:24s} {row['atom_steps_per_s']:.3e} /s  {row['atom_steps_per_cpu_s']:.3e} "
             f"/CPU s  {row['cost_us_per_step_cpu']:+.1f} us/step  ({row['change']})")
    return rows
