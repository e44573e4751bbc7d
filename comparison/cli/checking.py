"""What the `flume` command checks before any work: every numeric option through one
validator (`number`, applied to every int/float option of the parser by `guard_numbers`),
every `--out` through `check_out`, and the parser's own errors as one line with exit 2.
Anything else that goes wrong becomes one line plus a log file holding the traceback
(`log_traceback`)."""
import argparse
import math
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

from cases import CaseError
from cases.fields import shown

MESSAGE_MAX_CHARS = 600


class FlumeParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line ('flume COMMAND: error: ...', exit 2),
    without the usage block."""

    def error(self, message):
        print(one_line(f"{self.prog}: error: {message} (see {self.prog} --help)"),
              file=sys.stderr)
        raise SystemExit(2)


class Number:
    """An argparse type: an int or float, finite, above `low` (inclusive or not).
    Its error names the value and what is allowed (argparse adds the option)."""

    def __init__(self, kind=float, low=0.0, inclusive=False, unit=""):
        self.kind, self.low, self.inclusive, self.unit = kind, low, inclusive, unit
        self.__name__ = f"{'whole number' if kind is int else 'number'}"

    def allowed(self):
        what = "a whole number" if self.kind is int else "a number"
        if self.low is None:
            return f"{what} (finite){' ' + self.unit if self.unit else ''}"
        return (f"{what} {'>=' if self.inclusive else '>'} {self.low:g}"
                f"{' ' + self.unit if self.unit else ''}")

    def __call__(self, text):
        try:
            value = self.kind(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{shown(text)}: not {self.allowed()}; allowed: "
                                             f"{self.allowed()}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{shown(text)}: not finite; allowed: "
                                             f"{self.allowed()}")
        if self.low is not None and (value < self.low if self.inclusive else value <= self.low):
            raise argparse.ArgumentTypeError(f"{shown(text)}: out of range; allowed: "
                                             f"{self.allowed()}")
        return value


def number(kind=float, low=0.0, inclusive=False, unit=""):
    return Number(kind, low, inclusive, unit)


# options whose range is not "> 0" (whole numbers: >= 1); every other int/float option of
# every command is positive (guard_numbers)
SPECIAL_RANGES = {
    "--slope": (float, None, True),  # the case's range checks it
    "--seed": (int, 0, True),
    "--impact-sound-speed": (float, 0.0, True),  # 0: one c throughout
    "--order": (float, 0.0, False),
    "--mu-min-depth": (float, 0.0, True),  # 0: mu(I) from every depth
}


def guard_numbers(parser):
    """Give every option of parser and its subparsers typed int or float the one
    validator: > 0 (whole numbers >= 1) unless SPECIAL_RANGES says otherwise."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                guard_numbers(sub)
            continue
        if action.type not in (int, float):
            continue
        name = max(action.option_strings, key=len) if action.option_strings else action.dest
        kind, low, inclusive = SPECIAL_RANGES.get(name, (action.type, 1 if action.type is int
                                                         else 0.0, action.type is int))
        action.type = number(kind, low, inclusive)


def check_out(value, option="--out", expect="folder"):
    """Refuse an output path that cannot be written: for a folder, a path naming an existing
    file; for a file, an existing folder; in both cases a location whose nearest existing
    folder is not writable. Writes nothing. CaseError naming the option."""
    if value is None:
        return
    path = Path(value)
    if len(str(value)) > 4000 or any(len(part) > 255 for part in path.parts):
        raise CaseError(f"{option} = {shown(str(value))}: too long; allowed: a path of at most "
                        f"4000 characters, each name at most 255")
    if expect == "folder" and path.exists() and not path.is_dir():
        raise CaseError(f"{option} = {str(value)!r}: an existing file; allowed: a folder (new "
                        f"or existing)")
    if expect == "file" and path.is_dir():
        raise CaseError(f"{option} = {str(value)!r}: an existing folder; allowed: a file path")
    probe = path if (expect == "folder" and path.is_dir()) else path.parent
    probe = probe.resolve() if str(probe) else Path.cwd()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise CaseError(f"{option} = {str(value)!r}: {probe} is a file, not a folder; allowed: "
                        f"a path under a writable folder")
    if not _writable(probe):
        raise CaseError(f"{option} = {str(value)!r}: folder {probe} is not writable; allowed: "
                        f"a path under a writable folder")


def _writable(folder):
    """Whether a file can be made in folder (tried: made and removed at once; access bits
    say nothing for root or on a read-only mount)."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".flume-write-check-")
    except OSError:
        return False
    os.close(fd)
    os.unlink(name)
    return True


def one_line(text, limit=MESSAGE_MAX_CHARS):
    """text on one line, cut to limit characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"


def log_traceback(argv):
    """Write the current exception's traceback (and the command line) to a log file;
    its path. The folder: FLUME_LOG_DIR, else <tmp>/flume-logs."""
    folder = Path(os.environ.get("FLUME_LOG_DIR") or Path(tempfile.gettempdir()) / "flume-logs")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"flume-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.log"
        path.write_text(f"command: flume {' '.join(map(str, argv))}\n\n{traceback.format_exc()}")
        return path
    except OSError:
        return None
