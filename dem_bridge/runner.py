"""Run LIGGGHTS as a subprocess in its own working folder.

The LIGGGHTS library API kills the calling process on an ERROR and ignores
`include`, so the executable is run instead: `stdbuf -oL liggghts -in DECK
-log log.liggghts` with stdout and stderr captured line-buffered in
log_screen.txt (with buffered stdout the ERROR line is lost on abort; `-screen
none` segfaults when an STL is read). N > 1 ranks run under `mpirun -np N`
(`--allow-run-as-root` added when running as root). A LIGGGHTS "ERROR" line
becomes a LiggghtsError carrying the line and the log path.
"""
import os
import re
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

INSTALL_COMMAND = ("apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y "
                   "--no-install-recommends liggghts")
EXECUTABLE_ENV = "FLUME_LIGGGHTS"  # overrides the executable found on PATH
SCREEN_NAME = "log_screen.txt"
LOG_NAME = "log.liggghts"

_LOOP = re.compile(r"Loop time of\s+(\S+)\s+on\s+(\d+)\s+procs\s+for\s+(\d+)\s+steps\s+with"
                   r"\s+(\d+)\s+atoms")
_VERSION = re.compile(r"LIGGGHTS \(Version ([^,)]+)")


class LiggghtsNotFoundError(RuntimeError):
    """The LIGGGHTS executable (or mpirun for several ranks) is not installed."""


class LiggghtsError(RuntimeError):
    """LIGGGHTS stopped on an ERROR (or died). error_line: its line; log_path: the log."""

    def __init__(self, error_line, log_path, detail=""):
        self.error_line = error_line
        self.log_path = Path(log_path)
        message = f"LIGGGHTS failed: {error_line} (log: {self.log_path})"
        if detail:
            message += f"\n{detail}"
        super().__init__(message)


@dataclass(frozen=True)
class Loop:
    """One `run` of a LIGGGHTS log: wall seconds, ranks, steps, atoms at its end."""

    seconds: float
    ranks: int
    steps: int
    atoms: int


@dataclass(frozen=True)
class LiggghtsRun:
    """What a finished LIGGGHTS run left: paths, wall time [s], loops, warnings, version."""

    work_dir: Path
    screen_path: Path
    log_path: Path
    wall_time_s: float
    ranks: int
    loops: tuple = ()
    warnings: tuple = ()
    version: str = "unknown"
    command: tuple = field(default=())

    @property
    def atom_steps(self):
        """Sum over the loops of steps x atoms (atoms at each loop's end)."""
        return sum(loop.steps * loop.atoms for loop in self.loops)

    @property
    def loop_seconds(self):
        """Wall seconds LIGGGHTS spent inside its time loops."""
        return sum(loop.seconds for loop in self.loops)

    @property
    def atom_steps_per_second(self):
        """atom_steps / loop_seconds [1/s] (0 when no loop ran)."""
        seconds = self.loop_seconds
        return self.atom_steps / seconds if seconds > 0.0 else 0.0


def find_liggghts(ranks=1):
    """The command prefix that runs LIGGGHTS on `ranks` ranks (a list of strings).

    Raises LiggghtsNotFoundError, naming the install command, when the
    executable (or mpirun for ranks > 1) is missing. Nothing is run.
    """
    executable = os.environ.get(EXECUTABLE_ENV) or shutil.which("liggghts")
    if not executable or not Path(executable).exists():
        raise LiggghtsNotFoundError(
            "the LIGGGHTS executable 'liggghts' was not found on PATH"
            + (f" (nor at ${EXECUTABLE_ENV}={os.environ[EXECUTABLE_ENV]!r})"
               if os.environ.get(EXECUTABLE_ENV) else "")
            + f"; install it with: {INSTALL_COMMAND}")
    prefix = [executable]
    stdbuf = shutil.which("stdbuf")
    if stdbuf:
        prefix = [stdbuf, "-oL", "-eL"] + prefix
    if ranks > 1:
        mpirun = shutil.which("mpirun")
        if not mpirun:
            raise LiggghtsNotFoundError(
                f"{ranks} ranks need 'mpirun', which was not found on PATH; it comes with "
                f"the LIGGGHTS package: {INSTALL_COMMAND}")
        mpi = [mpirun]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            mpi.append("--allow-run-as-root")
        prefix = mpi + ["-np", str(int(ranks))] + prefix
    return prefix


def parse_loops(text):
    """The Loop records ('Loop time of ...' lines) of a LIGGGHTS log text."""
    return tuple(Loop(seconds=float(m.group(1)), ranks=int(m.group(2)), steps=int(m.group(3)),
                      atoms=int(m.group(4))) for m in _LOOP.finditer(text))


def first_error_line(text):
    """The first LIGGGHTS ERROR line of a log text, or None."""
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("ERROR"):
            return stripped
    return None


def _warnings(text):
    seen = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("WARNING") and stripped not in seen:
            seen.append(stripped)
    return tuple(seen)


def _die_with_parent():
    """In the child before exec: ask Linux to SIGTERM LIGGGHTS (or mpirun) when the
    Python process that started it dies, so a killed campaign worker leaves no LIGGGHTS
    running on. No-op where prctl is unavailable."""
    try:
        import ctypes
        import signal

        pr_set_pdeathsig = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def run_liggghts(deck_name, work_dir, ranks=1, timeout_s=None, extra_args=()):
    """Run LIGGGHTS on the input file `deck_name` inside `work_dir`; return a LiggghtsRun.

    ranks: MPI ranks (1 runs the executable directly). timeout_s: wall-clock
    limit [s] (None: none). Raises LiggghtsNotFoundError before anything runs
    when LIGGGHTS is missing, LiggghtsError on an ERROR line, a non-zero exit or
    a timeout.
    """
    prefix = find_liggghts(ranks)
    work_dir = Path(work_dir)
    if not (work_dir / deck_name).exists():
        raise FileNotFoundError(f"LIGGGHTS input {work_dir / deck_name} does not exist")
    screen_path = work_dir / SCREEN_NAME
    log_path = work_dir / LOG_NAME
    command = prefix + ["-in", str(deck_name), "-log", LOG_NAME, "-nocite"] + list(extra_args)
    env = dict(os.environ)
    # OpenMPI refuses root without these; harmless otherwise.
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    start = time.perf_counter()
    with open(screen_path, "w") as screen:
        process = subprocess.Popen(command, cwd=work_dir, stdout=screen,
                                   stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                   preexec_fn=_die_with_parent)
        try:
            returncode = process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            raise LiggghtsError(f"timed out after {timeout_s} s", screen_path) from None
    wall_time = time.perf_counter() - start
    text = screen_path.read_text(errors="replace")
    error = first_error_line(text)
    if error is None and log_path.exists():
        error = first_error_line(log_path.read_text(errors="replace"))
    if error is not None:
        raise LiggghtsError(error, screen_path)
    if returncode != 0:
        tail = "\n".join(text.splitlines()[-15:])
        raise LiggghtsError(f"exit code {returncode} without an ERROR line", screen_path,
                            detail=f"last lines of the log:\n{tail}")
    version = _VERSION.search(text)
    return LiggghtsRun(work_dir=work_dir, screen_path=screen_path, log_path=log_path,
                       wall_time_s=wall_time, ranks=int(ranks), loops=parse_loops(text),
                       warnings=_warnings(text),
                       version=version.group(1).strip() if version else "unknown",
                       command=tuple(command))
