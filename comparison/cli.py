"""The `flume` command: validations, benchmarks and runs of flume-impact."""
import argparse
import json
import sys
from pathlib import Path

from cases import CaseError


def _threads(value):
    if value:
        import numba
        numba.set_num_threads(min(value, numba.config.NUMBA_NUM_THREADS))


def _emit(summary, as_json, keys):
    for key in keys:
        if key in summary:
            value = summary[key]
            print(f"{key}: {value:.6g}" if isinstance(value, float) else f"{key}: {value}")
    if as_json:
        print(json.dumps(summary, default=float))


def _report_validation(summary, out, as_json, keys):
    """Print a validation's folder, failure (with a hint) and figures; the exit code."""
    print(f"results folder: {out}")
    if summary.get("failure"):
        hint = ("; --count-penetrations lets the run go on and counts them"
                if "through a wall" in summary["failure"] else "")
        print(f"flume: run failed: {summary['failure']} (figures from the samples "
              f"before it{hint})", file=sys.stderr)
    _emit(summary, as_json, keys)
    return 0 if summary["status"] != "failed" else 1


def cmd_validate_film(args):
    from comparison.validation.film import film_case, run_film

    case = film_case(args.material, args.layers, args.case)
    if args.end_time:
        case = case.with_run(end_time=args.end_time)
    out = Path(args.out or f"results/film_{args.material}_{args.layers}layers")
    result = run_film(case, out, allow_coarse=args.allow_coarse, progress=not args.quiet,
                      threads=args.threads)
    print(f"results folder: {out}")
    _emit(result.summary, args.json, ["status", "flow_thickness_m", "u_plug_m_s",
                                      "u_plug_analytic_m_s", "u_plug_rel_error",
                                      "profile_rel_l2_error", "particles", "steps",
                                      "simulated_time_s", "wall_time_s", "particle_steps_per_s"])
    return 0


def cmd_validate_dambreak(args):
    from comparison.validation.dambreak import SUMMARY_KEYS, dambreak_case, run_dambreak

    _threads(args.threads)
    case = dambreak_case(args.spacing, args.case, sound_speed=args.sound_speed,
                         end_time=args.end_time)
    out = Path(args.out or f"results/dambreak_{1e3 * case.sph.particle_spacing:g}mm")
    result = run_dambreak(case, out, allow_coarse=args.allow_coarse, progress=not args.quiet,
                          snapshots=not args.no_snapshots,
                          stop_at_penetration=not args.count_penetrations)
    return _report_validation(result.summary, out, args.json, SUMMARY_KEYS)


def cmd_validate_collapse(args):
    from comparison.validation.collapse import SUMMARY_KEYS, collapse_case, run_collapse

    _threads(args.threads)
    case = collapse_case(args.spacing, args.case, across=args.across,
                         sound_speed=args.sound_speed, end_time=args.end_time)
    across = round(case.scene.column_width / case.sph.particle_spacing)
    out = Path(args.out or f"results/collapse_{across}across")
    result = run_collapse(case, out, allow_coarse=args.allow_coarse, progress=not args.quiet,
                          stop_at_penetration=not args.count_penetrations)
    return _report_validation(result.summary, out, args.json, SUMMARY_KEYS)


def cmd_bench_sph(args):
    from sph.benchmark import run_benchmark

    _threads(args.threads)
    summary = run_benchmark(args.particles, args.steps, measure_memory=not args.no_memory)
    _emit(summary, args.json, ["particles", "steps", "threads", "particle_steps_per_s",
                               "seconds_per_step", "seconds_per_step_neighbour_search",
                               "seconds_per_step_strain_rate", "seconds_per_step_forces",
                               "seconds_per_step_integration", "peak_rss_mb",
                               "memory_per_particle_bytes"])
    return 0


def cmd_show(args):
    from cases import load_case
    from comparison.show import draw_scene

    case = load_case(args.case)
    out = Path(args.out or f"results/{case.name}_scene.png")
    draw_scene(case, out)
    print(f"scene drawn: {out}")
    return 0


def cmd_run(args):
    from cases import load_case
    from comparison.pair import run_pair

    case = load_case(args.case)
    if args.slope is not None:
        case = case.with_scene(slope_deg=args.slope)
    if args.end_time:
        case = case.with_run(end_time=args.end_time)
    if case.solver == "sph":
        from sph.flume_run import run_flume

        if args.spacing:
            case = case.with_sph(particle_spacing=args.spacing)
        from sph.model import check_resolution
        check_resolution(case, args.allow_coarse)

        def run_solver(c, out_dir):
            return run_flume(c, out_dir, allow_coarse=args.allow_coarse,
                             progress=not args.quiet, threads=args.threads, resume=args.resume)
    else:
        from comparison.grain_records import write_common_records
        from dem_bridge.flume import run_grain_flume

        def run_solver(c, out_dir):
            return write_common_records(c, run_grain_flume(c, out_dir, ranks=args.ranks))
    out = Path(args.out or f"results/{case.name}_{case.scene.slope_deg:g}deg")
    summary = run_pair(case, out, run_solver, obstacle_height=args.obstacle_height)
    print(f"results folder: {out}")
    _emit(summary, args.json, ["flow_thickness_m", "depth_averaged_velocity_m_s",
                               "front_velocity_m_s", "froude_front", "obstacle_height_m",
                               "p_peak_pa", "p_plateau_pa", "impact_time_s", "regime",
                               "dead_zone_length_m", "wall_time_s"])
    return 0


def cmd_bench_flume(args):
    from comparison.bench_flume import run_flume_benchmark

    summary = run_flume_benchmark(window_s=args.window, threads=args.threads)
    _emit(summary, args.json, ["window_wall_time_s", "window_steps", "particle_steps_per_s",
                               "estimated_particles", "estimated_steps",
                               "estimated_full_run_s"])
    return 0


def build_parser():
    parser = argparse.ArgumentParser(prog="flume", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    validate = sub.add_parser("validate", help="validations against analytic or measured data")
    vsub = validate.add_subparsers(dest="validation", required=True)
    film = vsub.add_parser("film", help="steady film on a 5 deg slope against Chen (1988)")
    film.add_argument("--layers", type=int, default=26, help="particle layers across the film")
    film.add_argument("--material", choices=["hb", "newtonian"], default="hb")
    film.add_argument("--case", help="a film case file instead of the shipped one")
    film.add_argument("--end-time", type=float, help="simulated time limit [s]")
    film.add_argument("--out", help="results folder")
    film.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    film.add_argument("--allow-coarse", action="store_true",
                      help="allow fewer than sph.min_layers layers across the film")
    film.add_argument("--threads", type=int, help="numba threads")
    film.add_argument("--quiet", action="store_true", help="no progress bar")
    film.set_defaults(func=cmd_validate_film)

    dambreak = vsub.add_parser("dambreak", help="dam break on a plate against Zhou et al. (1999)")
    dambreak.add_argument("--spacing", type=float, help="particle spacing [m] (default: the "
                          "case file's, 0.01)")
    dambreak.add_argument("--sound-speed", type=float, help="speed of sound c [m/s] (default: "
                          "10 x sqrt(2 g H))")
    dambreak.add_argument("--case", help="a dam-break case file instead of the shipped one")
    dambreak.add_argument("--end-time", type=float, help="simulated time [s] (default: t* = 6.2)")
    dambreak.add_argument("--out", help="results folder")
    dambreak.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    dambreak.add_argument("--no-snapshots", action="store_true", help="write no particle snapshots")
    dambreak.add_argument("--allow-coarse", action="store_true",
                          help="allow fewer than sph.min_layers layers across the column")
    dambreak.add_argument("--count-penetrations", action="store_true",
                          help="do not stop at the first particle through a wall: count them "
                          "(summary: wall_penetrations_max)")
    dambreak.add_argument("--threads", type=int, help="numba threads")
    dambreak.add_argument("--quiet", action="store_true", help="no progress bar")
    dambreak.set_defaults(func=cmd_validate_dambreak)

    collapse = vsub.add_parser("collapse", help="collapsing column (height/width 2): surge "
                               "front against Martin & Moyce and Koshizuka & Oka")
    resolution = collapse.add_mutually_exclusive_group()
    resolution.add_argument("--spacing", type=float, help="particle spacing [m], a divisor of the "
                            "column width 0.146 m (default: the case file's, 40 across)")
    resolution.add_argument("--across", type=int, help="particles across the column width")
    collapse.add_argument("--sound-speed", type=float, help="speed of sound c [m/s] (default: "
                          "10 x sqrt(2 g 2L))")
    collapse.add_argument("--case", help="a collapse case file instead of the shipped one")
    collapse.add_argument("--end-time", type=float, help="simulated time [s] (default: 0.3)")
    collapse.add_argument("--out", help="results folder")
    collapse.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    collapse.add_argument("--allow-coarse", action="store_true",
                          help="allow fewer than sph.min_layers layers across the column")
    collapse.add_argument("--count-penetrations", action="store_true",
                          help="do not stop at the first particle through a wall: count them "
                          "(summary: wall_penetrations_max)")
    collapse.add_argument("--threads", type=int, help="numba threads")
    collapse.add_argument("--quiet", action="store_true", help="no progress bar")
    collapse.set_defaults(func=cmd_validate_collapse)

    run = sub.add_parser("run", help="the pair: undisturbed run, H = h/0.86, obstacle run")
    run.add_argument("case", help="case file or shipped case name")
    run.add_argument("--slope", type=float, help="slope [deg]")
    run.add_argument("--spacing", type=float, help="particle spacing [m]")
    run.add_argument("--obstacle-height", type=float, help="obstacle height [m]: skips the "
                     "undisturbed run")
    run.add_argument("--end-time", type=float, help="simulated time of each run [s]")
    run.add_argument("--out", help="results folder")
    run.add_argument("--allow-coarse", action="store_true")
    run.add_argument("--resume", action="store_true", help="continue each run of the pair from "
                     "its checkpoint in the results folder (a killed run, or a longer end time)")
    run.add_argument("--threads", type=int, help="numba threads")
    run.add_argument("--ranks", type=int, help="MPI ranks of a LIGGGHTS flow run")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    run.set_defaults(func=cmd_run)

    show = sub.add_parser("show", help="draw a case's scene (PNG) from the case alone")
    show.add_argument("case", help="case file or shipped case name")
    show.add_argument("--out", help="PNG path")
    show.set_defaults(func=cmd_show)

    bench = sub.add_parser("bench", help="speed benchmarks (figures, never pass/fail)")
    bsub = bench.add_subparsers(dest="benchmark", required=True)
    sph = bsub.add_parser("sph", help="full Herschel-Bulkley SPH step on ~100,000 particles")
    sph.add_argument("--particles", type=int, default=100_000, help="fluid particles (about)")
    sph.add_argument("--steps", type=int, default=200, help="timed steps after warm-up")
    sph.add_argument("--threads", type=int, help="numba threads")
    sph.add_argument("--no-memory", action="store_true",
                     help="skip the two-size memory measurement")
    sph.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    sph.set_defaults(func=cmd_bench_sph)
    fl = bsub.add_parser("flume", help="mud flume window at 2.5 mm, 12 deg; estimate of a full "
                         "1.25 mm, 2 s obstacle run")
    fl.add_argument("--window", type=float, default=0.1, help="simulated window [s]")
    fl.add_argument("--threads", type=int, help="numba threads")
    fl.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    fl.set_defaults(func=cmd_bench_flume)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except CaseError as err:
        print(f"flume: case error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        print(f"flume: run failed: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
