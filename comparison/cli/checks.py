"""`flume check restart|inflow|reservoir|settings|dimension|grain-restart|peak-stop`: the mud
flume's restart, inflow, short-reservoir and settings checks (comparison.runs.flume_checks),
the grains' 2D-against-3D-slab and restart checks (comparison.runs.grain_checks) and what
the peak stops would change on a grain pair run to its end
(comparison.runs.peak_stop_check), one JSON object on stdout (the dimension check's progress
and table on stderr)."""
import json
import sys
from pathlib import Path

from cases import CaseError
from comparison.runs.flume_checks import CHECKS as FLUME_CHECKS
from comparison.runs.flume_checks import SHORT_RESERVOIR_M, base_case, short_reservoir_case
from comparison.runs.grain_checks import CHECKS as GRAIN_CHECKS
from comparison.runs.grain_checks import DEFAULT_OFFSET_DEG


def register(sub):
    """Add `flume check` to the `flume` command's subparsers."""
    parser = sub.add_parser("check", help="mud-flume checks: restart from the undisturbed "
                            "state, inflow against the reservoir, settings against the "
                            "study's; grains: dimension, 2D against the 3D slab, "
                            "grain-restart, the restarted obstacle run against one from "
                            "t = 0, and peak-stop, what the peak stops would change on a "
                            "pair run to its end (JSON on stdout)")
    parser.add_argument("check", choices=sorted({**FLUME_CHECKS, **GRAIN_CHECKS,
                                                 "peak-stop": None}))
    parser.add_argument("--spacing", type=float, default=0.005, help="particle spacing [m]")
    parser.add_argument("--slope", type=float, default=12.0, help="slope [deg]")
    parser.add_argument("--out", help="results folder (default results/flume_checks_<mm>mm; "
                        "grains: results/grain_<check>; peak-stop: the pair folder, "
                        "required)")
    parser.add_argument("--threads", type=int, default=1, help="numba threads")
    parser.add_argument("--sound-speeds", default="60,90",
                        help="settings: further speeds of sound [m/s] run at our eta_max")
    parser.add_argument("--variants", default="",
                        help="settings: run only these variants (comma-separated; ours and "
                        "study always), e.g. c_90,study_c_only")
    parser.add_argument("--end-time", type=float, default=2.0,
                        help="end time (cap) of each run [s]; runs stop earlier by the "
                        "plateau rules")
    parser.add_argument("--length", type=float, default=SHORT_RESERVOIR_M,
                        help="reservoir: the short reservoir's length [m], kept to the same "
                        "level at the gate")
    parser.add_argument("--offset", type=float, default=DEFAULT_OFFSET_DEG,
                        help="grains: each model's slope theta_min + offset [deg]")
    parser.add_argument("--seeds", type=int, default=3,
                        help="grains: seeds per dimension or variant (>= 2)")
    parser.add_argument("--summarize", action="store_true",
                        help="grains: run nothing; OUT/<check>.json from the finished "
                        "pairs in OUT")
    parser.set_defaults(func=cmd_check)


def cmd_check(args):
    """Run one check; prints its result as JSON."""
    if args.check == "peak-stop":
        from comparison.runs.peak_stop_check import peak_stop_check
        if not args.out:
            raise CaseError("flume check peak-stop: --out is required: the folder of a 2D "
                            "grain pair run to its end (flume run ... --no-plateau-stop)")
        print(json.dumps(peak_stop_check(Path(args.out)), indent=1, default=float))
        return 0
    if args.check in GRAIN_CHECKS:
        if args.seeds < 2:
            raise CaseError(f"--seeds = {args.seeds!r}: allowed: >= 2 (a standard error "
                            f"needs two seeds)")
        out = Path(args.out or f"results/grain_{args.check}")
        result = GRAIN_CHECKS[args.check](out, seeds=args.seeds, offset_deg=args.offset,
                                          progress=lambda text: print(text, file=sys.stderr),
                                          summarize_only=args.summarize)
        print(json.dumps(result, indent=1, default=float))
        return 0
    if not args.spacing > 0:
        raise CaseError(f"--spacing = {args.spacing!r}: allowed: > 0 m")
    if not args.end_time > 0:
        raise CaseError(f"--end-time = {args.end_time!r}: allowed: > 0 s")
    if args.threads < 1:
        raise CaseError(f"--threads = {args.threads!r}: allowed: >= 1")
    if args.check == "reservoir":  # the short reservoir's case, refused before any work
        short_reservoir_case(base_case(args.spacing, args.slope, args.end_time), args.length)
    out = Path(args.out or f"results/flume_checks_{args.spacing * 1e3:g}mm")
    out.mkdir(parents=True, exist_ok=True)
    extra = ({"sound_speeds": [float(c) for c in args.sound_speeds.split(",") if c.strip()],
              "only": [v.strip() for v in args.variants.split(",") if v.strip()] or None}
             if args.check == "settings" else {"length": args.length}
             if args.check == "reservoir" else {})
    result = FLUME_CHECKS[args.check](args.spacing, args.slope, out, threads=args.threads,
                                      end_time=args.end_time, **extra)
    print(json.dumps(result, indent=1, default=float))
    return 0
