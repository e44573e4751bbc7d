"""The `flume` command: validations, benchmarks and runs of flume-impact."""
import json
import logging
import os
import sys
from pathlib import Path

from cases import CaseError
from comparison.cli import checks, studies
from comparison.cli.checking import (FlumeParser, check_out, guard_numbers, log_traceback,
                                     one_line)
from comparison.report.validation_figures import draw_collapse, draw_dambreak, draw_film
from comparison.runs.threads import set_numba_threads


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
    from comparison.runs.validation.film import film_case, run_film

    case = film_case(args.material, args.layers, args.case)
    if args.end_time is not None:
        case = case.with_run(end_time=args.end_time)
    check_size(case, args.yes_big)
    out = Path(args.out or f"results/film_{args.material}_{args.layers}layers")
    _set_aside(out, args.overwrite)
    result = run_film(case, out, allow_coarse=args.allow_coarse, progress=not args.quiet,
                      threads=args.threads)
    draw_film(out)
    print(f"results folder: {out}")
    _emit(result.summary, args.json, ["status", "flow_thickness_m", "u_plug_m_s",
                                      "u_plug_analytic_m_s", "u_plug_rel_error",
                                      "profile_rel_l2_error", "particles", "steps",
                                      "simulated_time_s", "wall_time_s", "particle_steps_per_s"])
    return 0


def cmd_validate_dambreak(args):
    from comparison.runs.validation.dambreak import SUMMARY_KEYS, dambreak_case, run_dambreak

    set_numba_threads(args.threads)
    case = dambreak_case(args.spacing, args.case, sound_speed=args.sound_speed,
                         end_time=args.end_time)
    check_size(case, args.yes_big)
    out = Path(args.out or f"results/dambreak_{1e3 * case.sph.particle_spacing:g}mm")
    _set_aside(out, args.overwrite)
    result = run_dambreak(case, out, allow_coarse=args.allow_coarse, progress=not args.quiet,
                          snapshots=not args.no_snapshots,
                          stop_at_penetration=not args.count_penetrations,
                          study_sound_speeds=args.sound_speed_study or ())
    draw_dambreak(out)
    for sub in sorted(out.glob("sound_speed_*")):
        draw_dambreak(sub)
    return _report_validation(result.summary, out, args.json, SUMMARY_KEYS)


def cmd_validate_collapse(args):
    from comparison.runs.validation.collapse import SUMMARY_KEYS, collapse_case, run_collapse

    set_numba_threads(args.threads)
    case = collapse_case(args.spacing, args.case, across=args.across,
                         sound_speed=args.sound_speed, end_time=args.end_time)
    check_size(case, args.yes_big)
    across = round(case.scene.column_width / case.sph.particle_spacing)
    out = Path(args.out or f"results/collapse_{across}across")
    _set_aside(out, args.overwrite)
    result = run_collapse(case, out, allow_coarse=args.allow_coarse, progress=not args.quiet,
                          stop_at_penetration=not args.count_penetrations)
    draw_collapse(out)
    return _report_validation(result.summary, out, args.json, SUMMARY_KEYS)


def cmd_bench_sph(args):
    from sph.benchmark import run_benchmark

    from comparison.runs.reference_speed import with_reference

    set_numba_threads(args.threads)
    summary = run_benchmark(args.particles, args.steps, measure_memory=not args.no_memory)
    # the C reference sweep on as many threads, measured in the same call
    summary = with_reference(summary, "particle_steps_per_s", threads=summary["threads"])
    _emit(summary, args.json, ["particles", "steps", "threads", "particle_steps_per_s",
                               "particle_steps_per_s_whole_run", "seconds_per_step",
                               "seconds_per_step_neighbour_search",
                               "seconds_per_step_strain_rate", "seconds_per_step_forces",
                               "seconds_per_step_integration", "share_at_viscosity_max",
                               "peak_rss_mb", "memory_per_particle_bytes",
                               "reference_sweeps_per_s", "ratio_to_reference",
                               "reference_source"])
    return 0


def cmd_show(args):
    from cases import load_case
    from comparison.report.scene import draw_scene

    case = load_case(args.case)
    out = Path(args.out or f"results/{case.name}_scene.png")
    draw_scene(case, out)
    print(f"scene drawn: {out}")
    return 0


def check_size(case, yes_big):
    from comparison.runs.size_check import check_size as check

    return check(case, yes_big=yes_big)


def _options_for(case, args):
    """Refuse the options of `flume run` that do not apply to this case (CaseError)."""
    if getattr(case.scene, "obstacle_position", None) is None:
        raise CaseError(f"case {case.name!r}: scene.kind = {case.scene.kind!r}; flume run runs "
                        f"the pair on a flume case; allowed: scene.kind = 'flume' (film, tank: "
                        f"flume validate film / dambreak / collapse)")
    if case.solver == "dem":
        not_for = {"--spacing": args.spacing, "--impact-sound-speed": args.impact_sound_speed,
                   "--threads": args.threads}
        why = ("a grain case (material.kind = 'grain', run by LIGGGHTS; its "
               "resolution is the grain diameter); allowed for grains: --ranks, --slope, "
               "--end-time, --seed(s), --obstacle-height, --restart-upstream (2D), "
               "--full-obstacle-run, --resume (reuses the pair's finished runs)")
    else:
        not_for = {"--ranks": args.ranks}
        why = ("a mud case (material.kind = 'fluid', run by SPH); allowed for mud: --threads "
               "(numba threads) instead")
    for option, value in not_for.items():
        if value is not None:
            raise CaseError(f"{option} = {value!r}: does not apply to {why}")
    if args.restart_upstream is not None and (args.full_obstacle_run
                                              or args.obstacle_height is not None):
        other = "--full-obstacle-run" if args.full_obstacle_run else "--obstacle-height"
        raise CaseError(f"--restart-upstream = {args.restart_upstream!r}: does not apply with "
                        f"{other} (no restart from the undisturbed run); allowed: one of them")
    given = case.scene.obstacle_height
    if given is not None and args.obstacle_height is None:
        raise CaseError(f"scene.obstacle_height_m = {given!r} in case {case.name!r}: the pair "
                        f"replaces it by H = h / 0.86 from its undisturbed run; allowed: leave "
                        f"it out of the case file, or --obstacle-height {given!r} to run that "
                        f"obstacle alone")


def _superseded_name(folder):
    return next(folder.with_name(f"{folder.name}.superseded-{n}") for n in range(1, 10**6)
                if not folder.with_name(f"{folder.name}.superseded-{n}").exists())


def _set_aside(out, overwrite):
    """Before any work: a validation's folder that holds results is refused, or with
    overwrite moved to FOLDER.superseded-N."""
    if not (out.is_dir() and any(out.iterdir())):
        return
    if not overwrite:
        raise CaseError(f"--out = {str(out)!r}: holds results "
                        f"({', '.join(sorted(p.name for p in out.iterdir())[:4])}); allowed: "
                        f"another --out, or --overwrite (moves it to {out.name}.superseded-N)")
    kept = _superseded_name(out)
    out.rename(kept)
    print(f"--overwrite: the earlier results moved to {kept}")


def _check_results_folder(case, out, args):
    """Before any work: a results folder holding runs is continued only with --resume
    (each checkpoint checked to be this case's and this code's, nothing written), moved
    aside with --overwrite, refused otherwise. --resume with no checkpoint is refused."""
    from sph.simulation import check_checkpoint

    if args.resume and args.overwrite:
        raise CaseError("--resume and --overwrite: allowed: one of them (--resume continues "
                        "the runs in the folder, --overwrite moves them aside)")
    holds = out.is_dir() and any(out.iterdir())
    if args.resume and case.solver != "sph":
        # a LIGGGHTS run keeps no checkpoint: a resumed grain pair reuses its finished runs
        from cases.run_record import RUN_RECORD_FILE
        folders = [out / f"seed_{k}" for k in range(1, args.seeds + 1)] if args.seeds else [out]
        records = [f / run / RUN_RECORD_FILE for f in folders for run in ("undisturbed", "obstacle")]
        if not any(path.exists() for path in records):
            raise CaseError(f"--resume: no finished grain run in {out} (looked for "
                            f"{records[0]} and {records[1]}); allowed: a results folder of an "
                            f"interrupted pair of this case; for a fresh run leave --resume out")
        return
    if args.resume:
        folders = [out / f"seed_{k}" for k in range(1, args.seeds + 1)] if args.seeds else [out]
        checkpoints = [(f / run / "checkpoint.npz", run) for f in folders
                       for run in ("undisturbed", "obstacle")]
        found = [(path, run) for path, run in checkpoints if path.exists()]
        if not found:
            raise CaseError(f"--resume: no checkpoint in {out} (looked for "
                            f"{checkpoints[0][0]} and {checkpoints[1][0]}); allowed: a results "
                            f"folder of an interrupted run of this case; for a fresh run leave "
                            f"--resume out")
        for path, run in found:
            free = case.with_scene(obstacle_height=None)
            check_checkpoint(path, free if run == "undisturbed" else case.with_scene(
                obstacle_height=args.obstacle_height or 1.0),
                any_obstacle_height=args.obstacle_height is None and run == "obstacle")
        return
    if holds:
        if not args.overwrite:
            finished = (out / "summary.json").exists() or (out / "ensemble.json").exists()
            raise CaseError(f"--out = {str(out)!r}: holds {'a finished run' if finished else 'runs'}"
                            f" ({', '.join(sorted(p.name for p in out.iterdir())[:4])}); allowed: "
                            f"another --out, --overwrite (moves it to {out.name}.superseded-N)"
                            f"{'' if finished else ', or --resume to continue it'}")
        kept = _superseded_name(out)
        out.rename(kept)
        print(f"--overwrite: the earlier results moved to {kept}")


def cmd_run(args):
    from cases import load_case
    from comparison.runs.pair import SOLVER_DEFAULT, run_pair

    case = load_case(args.case)
    _options_for(case, args)
    if args.slope is not None:
        case = case.with_scene(slope_deg=args.slope)
    if args.end_time is not None:
        case = case.with_run(end_time=args.end_time)
    if args.seed is not None:
        from comparison.runs.ensemble import with_seed
        case = with_seed(case, args.seed)
    if case.solver == "sph":
        if args.spacing is not None:
            case = case.with_sph(particle_spacing=args.spacing)
        if args.impact_sound_speed is not None:
            case = case.with_sph(impact_sound_speed=args.impact_sound_speed or None)
        from sph.model import check_resolution
        check_resolution(case, args.allow_coarse)
    check_size(case, args.yes_big)
    out = Path(args.out or f"results/{case.name}_{case.scene.slope_deg:g}deg")
    _check_results_folder(case, out, args)
    from comparison.runs.solvers import make_solver
    solver = make_solver(case, threads=args.threads, ranks=args.ranks,
                         allow_coarse=args.allow_coarse, progress=not args.quiet,
                         resume=args.resume, grain_restart=args.restart_upstream is not None,
                         blow_up_retries=args.blow_up_retries)
    restart_upstream = SOLVER_DEFAULT if args.restart_upstream is None \
        else args.restart_upstream

    def pair(c, folder):
        return run_pair(c, folder, solver, obstacle_height=args.obstacle_height,
                        restart_upstream_m=None if args.full_obstacle_run
                        else restart_upstream, stop_on_plateau=not args.no_plateau_stop)
    if args.seeds:
        from comparison.runs.ensemble import run_seed_ensemble
        ensemble = run_seed_ensemble(case, out, args.seeds, pair,
                                     progress=(lambda text: None) if args.quiet else print)
        print(f"results folder: {out} (ensemble.json, ensemble.csv, seed_1 ... "
              f"seed_{args.seeds})")
        for key in ("flow_thickness_m", "depth_averaged_velocity_m_s", "volume_fraction",
                    "inertial_number", "effective_friction", "p_max_pa.global", "p_peak_pa",
                    "p_plateau_pa", "max_force_per_width_n_m"):
            stats = ensemble["numeric"].get(key)
            if stats:
                print(f"{key}: mean {stats['mean']:.6g}, std {stats['std']:.3g} "
                      f"({stats['n']} seeds)")
        if args.json:
            print(json.dumps(ensemble, default=float))
        return 0
    summary = pair(case, out)
    print(f"results folder: {out}")
    _emit(summary, args.json, ["flow_thickness_m", "depth_averaged_velocity_m_s",
                               "front_velocity_m_s", "froude_front", "obstacle_height_m",
                               "p_peak_pa", "p_plateau_pa", "impact_time_s", "regime",
                               "dead_zone_length_m", "started_from_s", "simulated_time_s",
                               "volume_fraction", "inertial_number", "effective_friction",
                               "wall_time_s"])
    return 0


def cmd_bench_grain(args):
    from comparison.runs.bench_grain import run_grain_benchmark

    summary = run_grain_benchmark(args.case, window_s=args.window, ranks=args.ranks,
                                  out_dir=args.out, repeats=args.repeats,
                                  fix_costs=args.fix_costs)
    _emit(summary, args.json, ["dimension", "atoms", "atom_steps_per_s", "plain_atom_steps_per_s",
                               "ratio_to_plain", "ratio_to_plain_cpu", "estimated_pair_s",
                               "estimated_pair_s_at_goal_machine",
                               "bench_grains", "window_s", "ranks", "window_wall_time_s",
                               "liggghts_wall_time_s", "atom_steps_per_s", "bridge_overhead_s",
                               "bridge_overhead_fraction", "estimated_default_atoms",
                               "estimated_default_steps", "estimated_default_run_s",
                               "estimated_default_pair_s",
                               "estimated_default_run_s_at_reference_rate",
                               "estimated_default_bridge_overhead_fraction"])
    return 0


def cmd_bench_flume(args):
    from comparison.runs.bench_flume import run_flume_benchmark

    from comparison.runs.reference_speed import with_reference

    summary = run_flume_benchmark(window_s=args.window, threads=args.threads)
    summary = with_reference(summary, "particle_steps_per_s")  # the machine's speed beside it
    _emit(summary, args.json, ["window_wall_time_s", "window_steps", "particle_steps_per_s",
                               "estimated_particles", "estimated_steps",
                               "estimated_full_run_s", "estimated_full_run_one_c_s",
                               "impact_span_s", "estimated_restarted_obstacle_run_s",
                               "estimated_pair_s", "reference_sweeps_per_s",
                               "ratio_to_reference", "reference_source"])
    return 0


def cmd_campaign(args):
    from cases.campaign import load_campaign
    from comparison.runs.campaign import estimate, run_campaign

    campaign = load_campaign(args.file)
    out = Path(args.out or f"results/campaign_{campaign.name}")
    if args.estimate or not args.resummarize:
        cost = estimate(campaign, out, args.workers, args.threads)
    if not args.estimate and not args.resummarize:
        # a long job says what it will cost before it starts
        print(f"estimate: {cost['pending']} pending case(s), about "
              f"{cost['wall_s'] / 60:.0f} min on {cost['workers']} worker(s) x "
              f"{cost['threads_per_case']} thread(s) ({cost['rates']['source']} rates; "
              f"`--estimate` lists every case)", flush=True)
    if args.estimate:
        for row in cost["cases"]:
            print(f"{row['case_id']:<40} {row['state']:<9} {row['particles']:>10.3g} particles"
                  f" {row['steps']:>10.3g} steps {row['seconds'] / 60:>8.1f} min")
        print(f"pending cases: {cost['pending']}; serial {cost['serial_s'] / 3600:.2f} h; on "
              f"{cost['workers']} workers x {cost['threads_per_case']} thread(s): "
              f"{cost['wall_s'] / 3600:.2f} h ({cost['rates']['source']} rates: SPH "
              f"{cost['rates']['sph']:.3g} particle-steps/s, DEM {cost['rates']['dem']:.3g} "
              f"atom-steps/s per case)")
        bases = {}
        for row in cost["cases"]:
            if row["state"] != "finished":
                bases[row["basis"]] = bases.get(row["basis"], 0) + 1
        for basis, count in bases.items():
            print(f"{count} pending case(s) charged with {basis}")
        for solver, scale in cost["cost_ratios"].items():
            points = "; ".join(f"{group}: " + ", ".join(f"x{r:.2f} at {s:g} deg" for s, r in pts)
                               for group, pts in scale["by_group"].items())
            print(f"{solver.upper()} pending cases scaled by the measured/estimated pair time "
                  f"of {scale['cases']} finished case(s), in 1 / slope within a group "
                  f"({points}), the median x{scale['ratio']:.2f} elsewhere")
        return 0
    if args.resummarize:
        from comparison.runs.campaign import resummarize
        table = resummarize(campaign, out)
        print(f"table: {out / 'table.csv'} ({len(table)} rows)")
        if args.report:
            from comparison.report.html import build_report
            print(f"report: {build_report(out)}")
        return 0
    outcomes, table = run_campaign(campaign, out, workers=args.workers, threads=args.threads,
                                   scheduler_address=args.scheduler,
                                   retry_failed=args.retry_failed, progress=not args.quiet)
    failed = [o for o in outcomes if o.status == "failed"]
    print(f"campaign folder: {out}")
    print(f"table: {out / 'table.csv'} ({len(table)} rows; "
          f"{int((table['status'] == 'finished').sum())} finished, "
          f"{int((table['status'] == 'failed').sum())} failed)")
    if args.report:
        from comparison.report.html import build_report
        print(f"report: {build_report(out)}")
    return 1 if failed else 0


def cmd_report(args):
    from comparison.report.html import build_report

    path = build_report(Path(args.folder), out=args.out, field_depth_m=args.field_depth,
                        field_density_kg_m3=args.field_density, studies_dir=args.studies)
    print(f"report: {path}")
    return 0


def cmd_calibrate(args):
    from cases import load_case
    from cases.case_file_edit import resolve_case_path, store_in_case_file
    from comparison.runs.calibration import (calibration_comment, calibration_summary,
                                             material_fields, run_calibration)

    path = resolve_case_path(args.case)
    case = load_case(path)
    if case.solver != "dem":
        raise CaseError(f"{args.case}: material.kind = {case.material.kind!r}; flume calibrate "
                        f"calibrates a grain material (material.kind = 'grain')")
    out = Path(args.out or f"results/{case.name}_calibration")
    progress = (lambda text: None) if args.quiet else print
    if args.refit:
        from comparison.runs.calibration import refit_calibration
        calibration = refit_calibration(case, out, progress=progress,
                                        mu_min_depth_d=args.mu_min_depth)
    else:
        from comparison.runs.calibration import DEFAULT_DEPTHS_D, DEFAULT_SLOPES_DEG
        calibration = run_calibration(case, out, slopes_deg=args.slopes or DEFAULT_SLOPES_DEG,
                                      depths_d=args.depths or DEFAULT_DEPTHS_D,
                                      end_time_s=args.end_time, length_d=args.length,
                                      width_d=args.width, jobs=args.jobs, progress=progress,
                                      mu_min_depth_d=args.mu_min_depth)
    summary = calibration_summary(calibration, case)
    print(f"results folder: {out}")
    for note in calibration.record.get("notes", []):
        print(f"note: {note}")
    fit = calibration.mu_of_i
    if fit is not None:
        print(f"mu(I): theta_min = {fit.theta_min_deg.value:.2f} +- {fit.theta_min_deg.sigma:.2f} "
              f"deg, theta_max = {fit.theta_max_deg.value:.2f} +- {fit.theta_max_deg.sigma:.2f} "
              f"deg, I0 = {fit.inertial_number_0.value:.3f} +- "
              f"{fit.inertial_number_0.sigma:.3f} ({fit.points} flowing runs, rms residual "
              f"{fit.rms_residual:.3g})")
    stop = calibration.h_stop
    if stop is not None:
        print(f"h_stop: theta_1 = {stop.theta_1_deg.value:.2f} +- {stop.theta_1_deg.sigma:.2f} "
              f"deg, theta_2 = {stop.theta_2_deg.value:.2f} +- {stop.theta_2_deg.sigma:.2f} deg, "
              f"L = {stop.length_diameters.value:.3g} +- {stop.length_diameters.sigma:.2g} d "
              f"({stop.points} depths)")
    if calibration.slope_range_deg:
        low, high = calibration.slope_range_deg
        print(f"recommended grain campaign slopes: {low:.1f} to {high:.1f} deg")
    if args.store:
        fields = store_in_case_file(path, material_fields(calibration),
                                    calibration_comment(calibration, case))
        print(f"stored in {path}: {', '.join(fields)}")
    if args.json:
        print(json.dumps(summary, default=float))
    return 0 if fit is not None else 1



def _retry_count(text):
    """--blow-up-retries: a whole number from 0 to 10."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 10:
        raise argparse.ArgumentTypeError(f"--blow-up-retries = {text!r}; allowed: a whole "
                                         f"number from 0 to 10")
    return value

def build_parser():
    parser = FlumeParser(prog="flume", description=__doc__)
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
    film.add_argument("--yes-big", action="store_true", help="go on with a run estimated big")
    film.add_argument("--overwrite", action="store_true", help="move a folder that holds results to FOLDER.superseded-N first")
    film.set_defaults(func=cmd_validate_film)

    dambreak = vsub.add_parser("dambreak", help="dam break on a plate against Zhou et al. (1999)")
    dambreak.add_argument("--spacing", type=float, help="particle spacing [m] (default: the "
                          "case file's, 0.01)")
    dambreak.add_argument("--sound-speed", type=float, help="speed of sound c [m/s] (default: "
                          "10 x sqrt(2 g H))")
    dambreak.add_argument("--case", help="a dam-break case file instead of the shipped one")
    dambreak.add_argument("--sound-speed-study", type=float, nargs="+", metavar="C",
                          help="also run at these speeds of sound [m/s]: first rise, first "
                          "peak and noise of each in the summary (sound_speed_study)")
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
    dambreak.add_argument("--yes-big", action="store_true", help="go on with a run estimated big")
    dambreak.add_argument("--overwrite", action="store_true", help="move a folder that holds results to FOLDER.superseded-N first")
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
    collapse.add_argument("--yes-big", action="store_true", help="go on with a run estimated big")
    collapse.add_argument("--overwrite", action="store_true", help="move a folder that holds results to FOLDER.superseded-N first")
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
                     "its checkpoint in the results folder (a killed run, or a longer end time); "
                     "grains: reuse the runs of the pair that finished, run the others afresh")
    run.add_argument("--blow-up-retries", type=_retry_count, metavar="N",
                     help="mud: a run that blows up goes back to its last checkpoint with "
                     "half the time-step factor, at most N times (default 2; 0: fail at once)")
    run.add_argument("--overwrite", action="store_true", help="the results folder holds "
                     "runs: move them aside (FOLDER.superseded-N) and run afresh")
    run.add_argument("--yes-big", action="store_true", help="go on with a run estimated "
                     "big (many particles, much of the memory) that still fits")
    run.add_argument("--restart-upstream", type=float,
                     help="start the obstacle run from the undisturbed run's state when its "
                     "front was this far [m] upstream of the obstacle (mud: default 0.2; "
                     "2D grains: only when given, e.g. 0.01; 3D grains: from t = 0)")
    run.add_argument("--full-obstacle-run", action="store_true",
                     help="run the obstacle run from t = 0 instead")
    run.add_argument("--no-plateau-stop", action="store_true",
                     help="run the obstacle run to --end-time even once the wall-pressure "
                     "plateau holds")
    run.add_argument("--impact-sound-speed", type=float,
                     help="mud: the obstacle run's speed of sound [m/s] over the impact "
                     "(sph.impact_sound_speed_m_s; 0: one c throughout)")
    run.add_argument("--threads", type=int, help="numba threads")
    run.add_argument("--ranks", type=int, help="MPI ranks of a LIGGGHTS flow run")
    run.add_argument("--seed", type=int, help="grains: dem.seed of the LIGGGHTS decks "
                     "(insertion and bed; the primes >= it are used); mud: "
                     "sph.realization_seed (start positions moved by <= 1e-6 spacing)")
    run.add_argument("--seeds", type=int, help="run the pair with this many seeds (grains) "
                     "or realizations (mud) into OUT/seed_1 ... and write OUT/ensemble.json "
                     "(mean, std of each key)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    run.set_defaults(func=cmd_run)

    campaign = sub.add_parser("campaign", help="run a campaign file's pairs on Dask (skips "
                              "finished cases, records failures, resumable)")
    campaign.add_argument("file", help="campaign file, or a shipped campaign name (quick, study)")
    campaign.add_argument("--out", help="campaign folder (default: results/campaign_NAME)")
    where = campaign.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="worker processes of the local Dask cluster "
                       "(default: the campaign file's)")
    where.add_argument("--scheduler", help="address of a running dask.distributed scheduler")
    campaign.add_argument("--threads", type=int, help="numba threads / MPI ranks per case")
    campaign.add_argument("--estimate", action="store_true", help="print the expected cost "
                          "and run nothing")
    campaign.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    campaign.add_argument("--resummarize", action="store_true", help="derive the finished "
                          "cases' summaries again from their records (after a change of the "
                          "measurement code) and rewrite the table; runs nothing")
    campaign.add_argument("--report", action="store_true", help="build the report at the end")
    campaign.add_argument("--quiet", action="store_true", help="no progress bar")
    campaign.set_defaults(func=cmd_campaign)

    studies.register(sub)  # flume study
    checks.register(sub)  # flume check
    report = sub.add_parser("report", help="HTML report (figures embedded) of a campaign folder")
    report.add_argument("folder", help="campaign folder (with table.csv)")
    report.add_argument("--out", help="HTML path (default: FOLDER/report/report.html)")
    report.add_argument("--studies", help="folder of `flume study` results whose sections "
                        "the report appends (default: FOLDER/studies; e.g. results/studies)")
    report.add_argument("--field-depth", type=float, default=1.0, metavar="M",
                        help="flow depth [m] of the field flow the field-scale table is "
                        "scaled to by Froude similarity (default 1)")
    report.add_argument("--field-density", type=float, default=2000.0, metavar="KG_M3",
                        help="bulk density [kg/m^3] of that field flow (default 2000)")
    report.set_defaults(func=cmd_report)

    calibrate = sub.add_parser("calibrate", help="fit h_stop(theta) and mu(I) of a grain "
                               "material from periodic chute flows (LIGGGHTS, one rank a run)")
    calibrate.add_argument("case", help="grain case file or shipped case name")
    calibrate.add_argument("--slopes", type=float, nargs="+", metavar="DEG",
                           help="slopes [deg] (default: 14 16 18 20 22 24)")
    calibrate.add_argument("--depths", type=float, nargs="+", metavar="D",
                           help="layer depths [grain diameters] (default: 3 5 8 12)")
    calibrate.add_argument("--end-time", type=float, default=0.6,
                           help="simulated time of each run [s] (a stopped layer ends sooner)")
    calibrate.add_argument("--length", type=float, default=20, help="cell length [d]")
    calibrate.add_argument("--width", type=float, default=4.0, help="cell width [d] (3D "
                           "cases; a 2D case's cells hold grains in one plane)")
    calibrate.add_argument("--jobs", type=int, default=1, help="runs at once (one core each)")
    calibrate.add_argument("--mu-min-depth", type=float, default=0.0, metavar="D",
                           help="fit mu(I) to the flows of layers at least D grain diameters "
                           "deep only (default 0: every depth; h_stop uses every run)")
    calibrate.add_argument("--out", help="results folder (default: results/CASE_calibration); "
                           "runs already measured there are reused")
    calibrate.add_argument("--store", action="store_true", help="write the fit into the case "
                           "file's [material] table, with the campaign slope range it "
                           "chose (campaign_slope_min/max_deg, for calibrated_slopes)")
    calibrate.add_argument("--refit", action="store_true", help="run nothing: measure again "
                           "and fit every finished run in --out (runs of several calls)")
    calibrate.add_argument("--quiet", action="store_true", help="no line per run")
    calibrate.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    calibrate.set_defaults(func=cmd_calibrate)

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
    gr = bsub.add_parser("grain", help="grain flume window on a small reservoir (LIGGGHTS): "
                         "atom-steps/s, bridge overhead, estimated default run wall time")
    gr.add_argument("--case", default="grain_avalanche_2d",
                    help="grain case (default: grain_avalanche_2d; grain_flume: the 3D slab)")
    gr.add_argument("--window", type=float, default=None,
                    help="simulated flow window [s] (default: 0.02 in 2D, 0.03 in 3D)")
    gr.add_argument("--repeats", type=int, default=2,
                    help="2D: runs of the deck and of the plain input, interleaved")
    gr.add_argument("--fix-costs", action="store_true",
                    help="2D: also time the deck without each of its fixes")
    gr.add_argument("--ranks", type=int, default=1, help="MPI ranks of the flow run")
    gr.add_argument("--out", help="keep the bench run's results folder here")
    gr.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    gr.set_defaults(func=cmd_bench_grain)
    guard_numbers(parser)  # every int/float option: > 0 (whole: >= 1) unless said otherwise
    return parser


# --out of these commands names a file (the others' a folder)
OUT_IS_FILE = {"report", "show"}


def main(argv=None):
    """The flume command. Exit 0 done, 1 a run or the program failed (one line; a log file
    holds the traceback of an unexpected error), 2 refused before any work (one line
    naming the option or key, the value and what is allowed)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, or FlumeParser.error (one line already printed)
        return stop.code if isinstance(stop.code, int) else 2
    try:
        if getattr(args, "out", None) is not None:
            check_out(args.out, expect="file" if args.command in OUT_IS_FILE else "folder")
        return args.func(args)
    except CaseError as err:
        print(one_line(f"flume: case error: {err}"), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("flume: interrupted", file=sys.stderr)
        return 130
    except RuntimeError as err:
        log = log_traceback(argv)
        print(one_line(f"flume: run failed: {err}") + (f" (traceback in {log})" if log else ""),
              file=sys.stderr)
        return 1
    except Exception as err:  # noqa: BLE001 - the one place every other error ends
        log = log_traceback(argv)
        print(one_line(f"flume: error: {type(err).__name__}: {err}")
              + (f" (traceback in {log})" if log else ""), file=sys.stderr)
        return 1


def console_main():
    """The `flume` console script (and `python -m comparison.cli`): main(), then leave
    without the interpreter's finalization. numba's TBB threading layer, which it picks
    once LIGGGHTS has brought libtbb, can spin in tbb::finalize at interpreter exit
    (numba issue 10556; seen here once: a `flume run` whose results were all written sat
    at 100 % CPU in unload_tbb). Every result is written atomically before main()
    returns, so the streams and log handlers are flushed and the process exits with
    main()'s code at once."""
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed or broken pipe: nothing more to say
            pass
    logging.shutdown()
    os._exit(0 if code is None else int(code))
