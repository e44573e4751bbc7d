"""`flume study convergence|tradeoff|stability|stiffness`: the argument parsers and commands."""
from pathlib import Path

from cases import CaseError
from comparison.runs.threads import set_numba_threads

from comparison.runs.studies.common import default_out


def _numbers(text, what):
    """'0.0025,0.0025/1.5,0.00125' -> floats; a/b tokens allowed (1.667 mm is 2.5 mm / 1.5,
    which typed as 0.00167 would not divide the scene's lengths)."""
    out = []
    for token in str(text).split(","):
        token = token.strip()
        if not token:
            continue
        try:
            if "/" in token:
                top, bottom = token.split("/", 1)
                out.append(float(top) / float(bottom))
            else:
                out.append(float(token))
        except (ValueError, ZeroDivisionError):
            raise CaseError(f"{what} {text!r}: allowed: comma-separated numbers (a/b allowed)") \
                from None
    if not out:
        raise CaseError(f"{what} {text!r}: allowed: at least one number")
    return out


def _parts(text, allowed):
    """The comma-separated parts of --parts, each one of `allowed` (CaseError otherwise)."""
    parts = tuple(p.strip() for p in text.split(",") if p.strip())
    if set(parts) - set(allowed):
        raise CaseError(f"--parts {text!r}: allowed: {', '.join(allowed)}")
    return parts


def cmd_convergence(args):
    from comparison.report.studies.convergence import report_convergence
    from comparison.runs.studies.convergence import QUICK_OVERRIDES, parse_overrides, run_convergence

    overrides = QUICK_OVERRIDES if args.quick else {}
    try:
        extra = parse_overrides(args.set)
    except ValueError as err:
        raise CaseError(str(err)) from None
    for table, values in extra.items():
        overrides = {**overrides, table: {**overrides.get(table, {}), **values}}
    spacings = _numbers(args.spacings or ("0.005,0.0025" if args.quick else
                                          "0.0025,0.0025/1.5,0.00125"), "--spacings")
    if any(s <= 0 for s in spacings):
        raise CaseError(f"--spacings {args.spacings!r}: allowed: spacings > 0 m")
    thicknesses = _numbers(args.sensor_thickness, "--sensor-thickness")
    if args.seeds < 1:
        raise CaseError(f"--seeds {args.seeds}: allowed: a whole number >= 1")
    if args.slope:
        slopes = _numbers(args.slope, "--slope")
    else:
        from cases import load_case
        slopes = [load_case(args.case).scene.slope_deg]
    threads = args.threads or 1
    out = Path(args.out or default_out("convergence"))
    run_convergence(args.case, slopes, spacings, thicknesses, out,
                    obstacle_height=args.obstacle_height, overrides=overrides,
                    workers=args.workers or 1, threads=threads,
                    working_spacing=args.working_spacing, exponent=args.order,
                    progress=not args.quiet, seeds=args.seeds)
    report_convergence(out)
    return 0


def cmd_stability(args):
    from comparison.report.studies.stability import report_stability
    from comparison.runs.studies.stability_study import run_stability

    threads = set_numba_threads(args.threads or 1)
    parts = _parts(args.parts, ("time-step", "film", "dem"))
    settings = {}
    if args.layers:
        settings["layers"] = args.layers
    if args.window:
        settings["window_s"] = args.window
    out = Path(args.out or default_out("stability"))
    run_stability(out, quick=args.quick, threads=threads, parts=parts, settings=settings)
    report_stability(out)
    return 0


def cmd_tradeoff(args):
    from comparison.report.studies.tradeoff import report_tradeoff
    from comparison.runs.studies.tradeoff import run_tradeoff

    threads = set_numba_threads(args.threads or 1)
    parts = _parts(args.parts, ("film", "dambreak", "flume"))
    out = Path(args.out or default_out("tradeoff"))
    run_tradeoff(out, quick=args.quick, threads=threads, parts=parts)
    report_tradeoff(out)
    return 0


def cmd_stiffness(args):
    from comparison.cli.checking import check_out
    from comparison.report.studies.stiffness import report_stiffness
    from cases.campaign import SLOPE_RANGE_DEG
    from comparison.runs.studies.stiffness import run_stiffness

    slopes = _numbers(args.slopes, "--slopes")
    low, high = SLOPE_RANGE_DEG
    if any(not low < s < high for s in slopes):
        raise CaseError(f"--slopes {args.slopes!r}: allowed: slopes between {low:g} and "
                        f"{high:g} deg")
    stiffnesses = _numbers(args.stiffnesses, "--stiffnesses")
    if any(not k > 0 for k in stiffnesses):
        raise CaseError(f"--stiffnesses {args.stiffnesses!r}: allowed: stiffnesses > 0 N/m")
    fractions = _numbers(args.time_step_fractions, "--time-step-fractions") \
        if args.time_step_fractions else []
    if any(not 0.0 < f <= 1.0 for f in fractions):
        raise CaseError(f"--time-step-fractions {args.time_step_fractions!r}: allowed: "
                        "fractions of sqrt(m_min / kn) above 0 and at most 1")
    out = Path(args.out or default_out("stiffness"))
    check_out(str(out))
    threads = set_numba_threads(args.threads or 1)
    run_stiffness(out, slopes, stiffnesses, args.seeds, threads=threads,
                  progress=not args.quiet, fractions=fractions, workers=args.workers)
    report_stiffness(out)
    return 0


def register(sub):
    """Add `study` and its four subcommands to the `flume` subparsers."""
    study = sub.add_parser("study", help="numerical studies: convergence to zero spacing, "
                           "speed against accuracy, where methods fail (results/studies/)")
    ssub = study.add_subparsers(dest="study", required=True)

    conv = ssub.add_parser("convergence", help="P_max at several spacings and sensor "
                           "thicknesses on the campaign machinery, extrapolated to zero "
                           "spacing, and the affine correction of working-resolution values")
    conv.add_argument("case", help="flume case file or shipped case name (mud_flume)")
    conv.add_argument("--slope", help="slope(s) [deg], comma-separated (default: the case's)")
    conv.add_argument("--spacings", help="particle spacings [m], comma-separated, a/b allowed "
                      "(default 0.0025,0.0025/1.5,0.00125; --quick: 0.005,0.0025)")
    conv.add_argument("--sensor-thickness", default="4,6", help="wall-sensor thicknesses L_c in "
                      "particle spacings, comma-separated (default 4,6)")
    conv.add_argument("--obstacle-height", type=float, help="obstacle height [m] at every "
                      "spacing (default: H = h/0.86 from the pair at the coarsest spacing)")
    conv.add_argument("--working-spacing", type=float, help="spacing [m] whose values the "
                      "correction maps (default: the coarsest)")
    conv.add_argument("--order", type=float, help="fix the order p of P0 + a d^p (default: "
                      "fitted from 3 spacings, else 1)")
    conv.add_argument("--set", action="append", metavar="TABLE.KEY=VALUE",
                      help="override a case-file key, e.g. scene.obstacle_position_m=0.8 "
                      "(repeatable)")
    conv.add_argument("--seeds", type=int, default=1, help="realizations per spacing and "
                      "slope (sph.realization_seed; default 1): the fits run over all of them "
                      "and each spacing's mean and standard error are reported")
    conv.add_argument("--quick", action="store_true", help="shortened flume (reservoir 0.2 m, "
                      "wall 0.45 m downstream, 0.45 s) and spacings 5 and 2.5 mm")
    conv.add_argument("--out", help="study folder, a campaign folder too (default "
                      "results/studies/convergence)")
    conv.add_argument("--workers", type=int, help="Dask worker processes (default 1)")
    conv.add_argument("--threads", type=int, help="numba threads per case (default 1)")
    conv.add_argument("--quiet", action="store_true", help="no progress bar")
    conv.set_defaults(func=cmd_convergence)

    trade = ssub.add_parser("tradeoff", help="error against wall time for the film, the dam "
                            "break and a flume window; Pareto front and the defaults")
    trade.add_argument("--quick", action="store_true", help="fewer and coarser runs")
    trade.add_argument("--parts", default="film,dambreak,flume",
                       help="comma-separated: film, dambreak, flume")
    trade.add_argument("--out", help="study folder (default results/studies/tradeoff)")
    trade.add_argument("--threads", type=int, help="numba threads per run (default 1)")
    trade.set_defaults(func=cmd_tradeoff)

    stab = ssub.add_parser("stability", help="SPH time-step factor at blow-up over c and "
                           "eta_max, coarsest film within 10 %%, DEM time step at which "
                           "restitution drifts")
    stab.add_argument("--quick", action="store_true", help="fewer cells, factors and layers")
    stab.add_argument("--parts", default="time-step,film,dem",
                      help="comma-separated: time-step, film, dem")
    stab.add_argument("--layers", type=int, help="film layers of the time-step scan")
    stab.add_argument("--window", type=float, help="simulated window [s] of each time-step run")
    stab.add_argument("--out", help="study folder (default results/studies/stability)")
    stab.add_argument("--threads", type=int, help="numba threads per run (default 1)")
    stab.set_defaults(func=cmd_stability)

    stiff = ssub.add_parser("stiffness", help="the 2D grain pair (quick campaign scene) at "
                            "several normal stiffnesses kn (kt = kn/2, time step from kn), "
                            "seeds each: h, u, P_max and L_DZ against kn, and the softest "
                            "kn that leaves them unchanged")
    stiff.add_argument("--slopes", default="24,30", help="slopes [deg], comma-separated "
                       "(default 24,30)")
    stiff.add_argument("--stiffnesses", default="1e4,3e3,1e3", help="normal stiffnesses kn "
                       "[N/m], comma-separated; the case's own (the reference) is always run "
                       "(default 1e4,3e3,1e3)")
    stiff.add_argument("--time-step-fractions", help="time-step fractions dt / sqrt(m_min / "
                       "kn), comma-separated, each run at the case's kn beside the kn "
                       "variants (default: none; the case's own fraction is the reference)")
    stiff.add_argument("--seeds", type=int, default=3, help="seeds per (slope, variant) "
                       "(default 3)")
    stiff.add_argument("--workers", type=int, default=1, help="pairs run side by side "
                       "(default 1)")
    stiff.add_argument("--out", help="study folder (default results/studies/stiffness)")
    stiff.add_argument("--threads", type=int, help="LIGGGHTS ranks per run (default 1)")
    stiff.add_argument("--quiet", action="store_true", help="no progress bar")
    stiff.set_defaults(func=cmd_stiffness)
