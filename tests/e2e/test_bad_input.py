"""Bad options and inputs (issue 17): each refused before any work, exit 2, one line
naming the option or key, the value and what is allowed, no traceback, nothing written.
In process (comparison.cli.main), so the whole catalogue runs in seconds."""
import json
import os

import pytest

from comparison.cli import main

pytestmark = pytest.mark.unit

GOOD_CASE = None


def _mud_text():
    from cases import shipped_case_path
    return shipped_case_path("mud_flume").read_text()


def _campaign(tmp, body):
    path = tmp / "c.toml"
    path.write_text(body)
    return str(path)


def _second_end_time_line():
    """Line of the second of two end_time_s keys put right under [run] of the shipped
    case: where TOML reports the duplicate."""
    text = _mud_text()
    return text[:text.index("[run]\n")].count("\n") + 3


def _case_with(tmp, old, new, name="edited.toml"):
    text = _mud_text()
    assert old in text, old
    path = tmp / name
    path.write_text(text.replace(old, new, 1))
    return str(path)


MINIMAL_GROUP = '[[group]]\nname = "mud"\ncase = "mud_flume"\n'

# (id, argv builder(tmp) -> list, exit code, words the one line must hold)
CASES = [
    # every numeric option through one validator: zero, negative, not a number, not finite
    ("end-time-0", lambda t: ["run", "mud_flume", "--end-time", "0"], 2, ["--end-time", "'0'", "> 0"]),
    ("end-time-neg", lambda t: ["run", "mud_flume", "--end-time", "-1"], 2, ["--end-time", "-1"]),
    ("end-time-nan", lambda t: ["run", "mud_flume", "--end-time", "nan"], 2, ["--end-time", "not finite"]),
    ("end-time-text", lambda t: ["run", "mud_flume", "--end-time", "soon"], 2, ["--end-time", "soon"]),
    ("spacing-0", lambda t: ["run", "mud_flume", "--spacing", "0"], 2, ["--spacing", "> 0"]),
    ("spacing-neg", lambda t: ["run", "mud_flume", "--spacing", "-0.01"], 2, ["--spacing", "-0.01"]),
    ("threads-0", lambda t: ["run", "mud_flume", "--threads", "0"], 2, ["--threads", ">= 1"]),
    ("threads-neg", lambda t: ["run", "mud_flume", "--threads", "-2"], 2, ["--threads", "-2"]),
    ("threads-float", lambda t: ["run", "mud_flume", "--threads", "1.5"], 2, ["--threads", "whole number"]),
    ("seeds-0", lambda t: ["run", "mud_flume", "--seeds", "0"], 2, ["--seeds", ">= 1"]),
    ("seed-neg", lambda t: ["run", "mud_flume", "--seed", "-1"], 2, ["--seed", ">= 0"]),
    ("ranks-0", lambda t: ["run", "grain_flume", "--ranks", "0"], 2, ["--ranks", ">= 1"]),
    ("obstacle-height-0", lambda t: ["run", "mud_flume", "--obstacle-height", "0"], 2, ["--obstacle-height"]),
    ("restart-upstream-neg", lambda t: ["run", "mud_flume", "--restart-upstream", "-0.2"], 2, ["--restart-upstream"]),
    ("blow-up-retries-neg", lambda t: ["run", "mud_flume", "--blow-up-retries", "-3"], 2, ["--blow-up-retries", "'-3'", "0 to 10"]),
    ("check-grain-restart-seeds-1", lambda t: ["check", "grain-restart", "--seeds", "1", "--out", str(t / "r")], 2, ["--seeds", "two"]),
    ("impact-c-neg", lambda t: ["run", "mud_flume", "--impact-sound-speed", "-5"], 2, ["--impact-sound-speed", "-5", ">= 0"]),
    ("layers-0", lambda t: ["validate", "film", "--layers", "0"], 2, ["--layers", ">= 1"]),
    ("film-end-time-0", lambda t: ["validate", "film", "--end-time", "0"], 2, ["--end-time"]),
    ("dambreak-spacing-0", lambda t: ["validate", "dambreak", "--spacing", "0"], 2, ["--spacing"]),
    ("dambreak-c-neg", lambda t: ["validate", "dambreak", "--sound-speed", "-3"], 2, ["--sound-speed"]),
    ("dambreak-study-0", lambda t: ["validate", "dambreak", "--sound-speed-study", "25", "0"], 2, ["--sound-speed-study"]),
    ("collapse-across-0", lambda t: ["validate", "collapse", "--across", "0"], 2, ["--across"]),
    ("workers-neg", lambda t: ["campaign", "quick", "--workers", "-1"], 2, ["--workers", ">= 1"]),
    ("campaign-threads-0", lambda t: ["campaign", "quick", "--estimate", "--threads", "-1"], 2, ["--threads"]),
    ("field-depth-neg", lambda t: ["report", str(t), "--field-depth", "-1"], 2, ["--field-depth", "-1"]),
    ("field-density-0", lambda t: ["report", str(t), "--field-density", "0"], 2, ["--field-density"]),
    ("bench-particles-0", lambda t: ["bench", "sph", "--particles", "0"], 2, ["--particles"]),
    ("bench-window-neg", lambda t: ["bench", "flume", "--window", "-0.1"], 2, ["--window"]),
    ("bench-grain-2d-ranks-2", lambda t: ["bench", "grain", "--ranks", "2"], 2, ["--ranks 2", "one rank", "allowed: --ranks 1"]),
    ("calibrate-jobs-0", lambda t: ["calibrate", "grain_flume", "--jobs", "0"], 2, ["--jobs"]),
    ("calibrate-slopes-neg", lambda t: ["calibrate", "grain_flume", "--slopes", "20", "-1"], 2, ["--slopes"]),
    ("stability-layers-0", lambda t: ["study", "stability", "--layers", "0"], 2, ["--layers"]),
    ("convergence-workers-0", lambda t: ["study", "convergence", "mud_flume", "--workers", "0"], 2, ["--workers"]),
    ("check-threads-0", lambda t: ["check", "settings", "--threads", "0"], 2, ["--threads"]),
    ("check-reservoir-too-long", lambda t: ["check", "reservoir", "--length", "0.7", "--out", str(t / "r")], 2, ["--length", "0.62"]),
    ("stiffness-slope-90", lambda t: ["study", "stiffness", "--slopes", "24,90"], 2, ["--slopes", "'24,90'", "deg"]),
    ("stiffness-kn-0", lambda t: ["study", "stiffness", "--stiffnesses", "1e4,0"], 2, ["--stiffnesses", "> 0 N/m"]),
    ("stiffness-kn-text", lambda t: ["study", "stiffness", "--stiffnesses", "soft"], 2, ["--stiffnesses", "'soft'", "numbers"]),
    ("stiffness-seeds-0", lambda t: ["study", "stiffness", "--seeds", "0"], 2, ["--seeds"]),
    ("stiffness-time-step-fraction-0", lambda t: ["study", "stiffness", "--time-step-fractions", "0.176,0"], 2, ["--time-step-fractions", "'0.176,0'", "at most 1"]),
    ("stiffness-workers-0", lambda t: ["study", "stiffness", "--workers", "0"], 2, ["--workers", "'0'", ">= 1"]),
    ("stiffness-threads-0", lambda t: ["study", "stiffness", "--threads", "0"], 2, ["--threads"]),
    ("stiffness-out-is-file", lambda t: ["study", "stiffness", "--out", _file(t)], 2, ["--out", "existing file"]),
    ("check-dimension-seeds-1", lambda t: ["check", "dimension", "--seeds", "1", "--out", str(t / "d")], 2, ["--seeds", "two"]),
    # options that do not apply to the case
    ("spacing-for-grains", lambda t: ["run", "grain_flume", "--spacing", "0.01"], 2, ["--spacing", "0.01", "grain case"]),
    ("threads-for-grains", lambda t: ["run", "grain_flume", "--threads", "2"], 2, ["--threads", "grain case", "--ranks"]),
    ("impact-c-for-grains", lambda t: ["run", "grain_flume", "--impact-sound-speed", "100"], 2, ["--impact-sound-speed", "grain case"]),
    ("resume-for-grains-with-nothing-finished", lambda t: ["run", "grain_flume", "--resume", "--out", str(t / "g")], 2, ["--resume", "no finished grain run", "leave --resume out"]),
    ("ranks-for-mud", lambda t: ["run", "mud_flume", "--ranks", "2"], 2, ["--ranks", "mud case", "--threads"]),
    ("restart-with-full-run", lambda t: ["run", "mud_flume", "--restart-upstream", "0.3", "--full-obstacle-run"], 2, ["--restart-upstream", "--full-obstacle-run"]),
    ("film-is-no-flume", lambda t: ["run", "film_hb"], 2, ["film_hb", "scene.kind", "'flume'"]),
    ("obstacle-in-case-file", lambda t: ["run", _case_with(t, "[scene]\n", "[scene]\nobstacle_height_m = 0.03\n")], 2, ["scene.obstacle_height_m", "0.03", "h / 0.86", "--obstacle-height"]),
    # case files: names, keys, types, what the file is
    ("name-number", lambda t: ["run", _case_with(t, 'name = "mud_flume"', "name = 42")], 2, ["name = 42", "not a text"]),
    ("name-escapes", lambda t: ["run", _case_with(t, 'name = "mud_flume"', 'name = "../../escaped"')], 2, ["name", "escaped", "path separators"]),
    ("name-slash", lambda t: ["show", _case_with(t, 'name = "mud_flume"', 'name = "a/b"')], 2, ["name", "'a/b'"]),
    ("name-huge", lambda t: ["run", _case_with(t, 'name = "mud_flume"', 'name = "' + "x" * 100_000 + '"')], 2, ["name", "100002 characters"]),
    ("name-empty", lambda t: ["run", _case_with(t, 'name = "mud_flume"', 'name = ""')], 2, ["name = ''", "not a name"]),
    ("description-number", lambda t: ["show", _case_with(t, 'description = "', 'description = 5\nx = "')], 2, ["x"]),
    ("kind-in-run", lambda t: ["run", _case_with(t, "[run]\n", '[run]\nkind = "fast"\n')], 2, ["run", "unknown key", "kind"]),
    ("dem-table-in-mud", lambda t: ["run", _case_with(t, "[run]\n", "[dem]\n\n[run]\n")], 2, ["dem", "[sph]"]),
    ("material-kind-list", lambda t: ["show", _case_with(t, 'kind = "fluid"', "kind = [1]")], 2, ["material.kind", "allowed"]),
    ("duplicate-key", lambda t: ["run", _case_with(t, "[run]\n", "[run]\nend_time_s = 1.0\nend_time_s = 2.0\n")], 2, ["not valid TOML", f"line {_second_end_time_line()}", "edited.toml"]),
    ("case-binary", lambda t: ["run", _binary(t)], 2, ["not text", "case file"]),
    ("case-folder", lambda t: ["run", str(t)], 2, ["a folder", "case file"]),
    ("case-missing", lambda t: ["show", str(t / "nothing.toml")], 2, ["not found", "nothing.toml"]),
    ("case-path-name", lambda t: ["show", "../../etc/passwd"], 2, ["not found"]),
    ("spacing-too-fine", lambda t: ["run", _case_with(t, "particle_spacing_m = ", "particle_spacing_m = 0.00005 #")], 2, ["sph.particle_spacing_m", "GiB", "particles"]),
    # --out
    ("out-is-file", lambda t: ["run", "mud_flume", "--out", _file(t)], 2, ["--out", "existing file", "folder"]),
    ("out-under-file", lambda t: ["run", "mud_flume", "--out", _file(t) + "/sub"], 2, ["--out", "not a folder"]),
    ("out-unwritable", lambda t: ["run", "mud_flume", "--out", "/proc/flume-results"], 2, ["--out", "not writable"]),
    ("validate-out-is-file", lambda t: ["validate", "film", "--out", _file(t)], 2, ["--out", "existing file"]),
    ("show-out-is-folder", lambda t: ["show", "mud_flume", "--out", str(t)], 2, ["--out", "existing folder"]),
    # resume
    ("resume-no-checkpoint", lambda t: ["run", "mud_flume", "--resume", "--out", str(t / "r")], 2, ["--resume", "no checkpoint", "leave --resume out"]),
    ("resume-garbage-checkpoint", lambda t: ["run", "mud_flume", "--resume", "--out", _garbage_checkpoint(t)], 2, ["checkpoint", "damaged"]),
    ("resume-and-overwrite", lambda t: ["run", "mud_flume", "--resume", "--overwrite", "--out", _garbage_checkpoint(t)], 2, ["--resume", "--overwrite"]),
    ("finished-run-kept", lambda t: ["run", "mud_flume", "--out", _finished(t)], 2, ["--out", "finished run", "--overwrite"]),
    ("grain-too-many", lambda t: ["run", _big_grain_case(t), "--out", str(t / "g")], 2, ["reservoir_length_m", "grains", "memory"]),
    ("validation-kept", lambda t: ["validate", "film", "--layers", "6", "--allow-coarse", "--out", _finished(t)], 2, ["--out", "holds results", "--overwrite"]),
    ("dambreak-kept", lambda t: ["validate", "dambreak", "--out", _finished(t)], 2, ["--out", "holds results", "--overwrite"]),
    ("collapse-kept", lambda t: ["validate", "collapse", "--out", _finished(t)], 2, ["--out", "holds results", "--overwrite"]),
    # campaigns
    ("campaign-execution-5", lambda t: ["campaign", _campaign(t, 'name = "c"\nexecution = 5\n' + MINIMAL_GROUP)], 2, ["execution = 5", "not a table"]),
    ("campaign-overrides-3", lambda t: ["campaign", _campaign(t, 'name = "c"\n' + MINIMAL_GROUP + "overrides = 3\n")], 2, ["overrides = 3", "not a table"]),
    ("campaign-name-escapes", lambda t: ["campaign", _campaign(t, 'name = "../x"\n' + MINIMAL_GROUP)], 2, ["campaign.name", "../x"]),
    ("campaign-group-list", lambda t: ["campaign", _campaign(t, 'name = "c"\ngroup = [1, 2]\n')], 2, ["group"]),
    ("campaign-workers-0", lambda t: ["campaign", _campaign(t, 'name = "c"\n[execution]\nworkers = 0\n' + MINIMAL_GROUP)], 2, ["execution.workers = 0"]),
    ("campaign-case-duplicate-key", lambda t: ["campaign", _campaign(t, 'name = "c"\n[[group]]\nname = "mud"\ncase = "' + _case_with(t, "[run]\n", "[run]\nend_time_s = 1.0\nend_time_s = 2.0\n") + '"\n')], 2, ["not valid TOML"]),
    ("campaign-case-obstacle", lambda t: ["campaign", _campaign(t, 'name = "c"\n[[group]]\nname = "mud"\ncase = "' + _case_with(t, "[scene]\n", "[scene]\nobstacle_height_m = 0.03\n") + '"\n')], 2, ["scene.obstacle_height_m", "h / 0.86"]),
    ("campaign-binary", lambda t: ["campaign", _binary(t)], 2, ["campaign file", "not text"]),
    ("campaign-folder", lambda t: ["campaign", str(t)], 2, ["campaign file", "a folder"]),
    # reports on damaged folders
    ("report-empty-folder", lambda t: ["report", str(t)], 2, ["table.csv", "not found"]),
    ("report-missing-folder", lambda t: ["report", str(t / "none")], 2, ["not a folder"]),
    ("report-empty-table", lambda t: ["report", _table(t, "")], 2, ["table.csv", "empty"]),
    ("report-header-only", lambda t: ["report", _table(t, None, rows=0)], 2, ["table.csv", "no rows"]),
    ("report-truncated-row", lambda t: ["report", _table(t, None, cut=True)], 2, ["table.csv", "row", "incomplete"]),
    ("report-missing-column", lambda t: ["report", _table(t, None, drop="status")], 2, ["table.csv", "status"]),
    ("report-bad-status", lambda t: ["report", _table(t, None, status="done")], 2, ["table.csv", "status", "done"]),
]


def _binary(tmp):
    path = tmp / "binary.toml"
    path.write_bytes(bytes(range(256)) * 4)
    return str(path)


def _file(tmp):
    path = tmp / "a_file"
    path.write_text("keep me\n")
    return str(path)


def _garbage_checkpoint(tmp):
    folder = tmp / "garbage"
    (folder / "undisturbed").mkdir(parents=True)
    (folder / "undisturbed" / "checkpoint.npz").write_bytes(b"not a zip file at all")
    return str(folder)


def _big_grain_case(tmp):
    """The shipped grain flume with a reservoir 3 m deep: about 1e7 grains."""
    import re

    from cases import shipped_case_path

    text = shipped_case_path("grain_flume").read_text()
    text = re.sub(r"^reservoir_depth_m = .*$", "reservoir_depth_m = 3.0", text, flags=re.M)
    text = re.sub(r"^reservoir_wall_height_m = .*$", "reservoir_wall_height_m = 3.5", text,
                  flags=re.M)
    path = tmp / "big_grains.toml"
    path.write_text(text)
    return str(path)


def _finished(tmp):
    folder = tmp / "done"
    folder.mkdir()
    (folder / "summary.json").write_text(json.dumps({"schema_version": 1, "status": "plateau"}))
    return str(folder)


def _table(tmp, text, rows=2, cut=False, drop=None, status="finished"):
    from comparison.measurement.tidy import TABLE_COLUMNS

    folder = tmp / "campaign"
    folder.mkdir(exist_ok=True)
    if text is None:
        columns = [c for c in TABLE_COLUMNS if c != drop]
        lines = [",".join(columns)]
        for k in range(rows):
            values = {c: "" for c in columns}
            values.update(case_id=f"mud_{k}deg", status=status, material="mud",
                          slope_deg=str(5 + k))
            lines.append(",".join(values.get(c, "") for c in columns))
        text = "\n".join(lines) + "\n"
        if cut:
            text = text[:-len(lines[-1]) // 2 - 1]
    (folder / "table.csv").write_text(text)
    return str(folder)


def _snapshot(root):
    """Every path under root, files with their size and modification time (what 'nothing
    written' compares; a folder's own time changes with the --out writability probe, which
    makes and removes a file at once)."""
    out = {}
    for folder, dirs, files in os.walk(root):
        for name in dirs:
            out[os.path.join(folder, name)] = "folder"
        for name in files:
            stat = os.lstat(os.path.join(folder, name))
            out[os.path.join(folder, name)] = (stat.st_size, stat.st_mtime_ns)
    return out


@pytest.mark.parametrize("name,argv,code,words", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_before_any_work(name, argv, code, words, tmp_path, monkeypatch,
                                               capsys):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)  # default results/ folders would land here
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    args = argv(inputs)
    capsys.readouterr()
    before = _snapshot(tmp_path)
    assert main(args) == code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and len(err) < 1000
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert _snapshot(tmp_path) == before  # nothing written, nothing moved
    assert not (work / "results").exists()


def test_unexpected_error_is_one_line_and_a_log(tmp_path, monkeypatch, capsys):
    import comparison.cli as cli

    def broken(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setenv("FLUME_LOG_DIR", str(tmp_path / "logs"))
    parser = cli.build_parser
    monkeypatch.setattr(cli, "cmd_show", broken)

    def patched():
        p = parser()
        for action in p._actions:
            if hasattr(action, "choices") and isinstance(action.choices, dict) and "show" in action.choices:
                action.choices["show"].set_defaults(func=broken)
        return p
    monkeypatch.setattr(cli, "build_parser", patched)
    assert cli.main(["show", "mud_flume"]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "ZeroDivisionError" in err and "traceback in" in err
    log = next((tmp_path / "logs").iterdir())
    assert "Traceback" in log.read_text() and "broken" in log.read_text()


def test_overwrite_moves_a_finished_run_aside(tmp_path, monkeypatch):
    """--overwrite never deletes: the old folder becomes FOLDER.superseded-1 (the run
    itself is stopped before any simulation by a bad obstacle height here)."""
    done = tmp_path / "done"
    done.mkdir()
    (done / "summary.json").write_text("{}")
    from comparison.cli import _check_results_folder
    from cases import load_case

    class Args:
        resume, overwrite, seeds, obstacle_height = False, True, None, None
    _check_results_folder(load_case("mud_flume"), done, Args)
    assert not done.exists()
    assert (tmp_path / "done.superseded-1" / "summary.json").read_text() == "{}"
