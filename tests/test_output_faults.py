"""Output faults end in one line and exit 2, never a traceback, and leave nothing half written.

Each case writes where a user might point --out by mistake: a kernel pseudo-file system, a folder, a
missing folder, a path under a file, a device that is always full; multi-file commands write all
their outputs or none, and check every target before any work is written.
"""
import errno
import json
import os
from pathlib import Path

import pytest
from conftest import SAMPLES


def _one_line_exit_2(r):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and err.startswith("shipid: error:"), err
    return err


@pytest.mark.parametrize("target,needle", [
    ("/proc/shipid_test.csv", "/proc"), ("/sys/shipid_test.csv", "/sys"), ("/dev/full", "not a regular file"),
])
def test_special_targets(cli, tmp_path, target, needle):
    err = _one_line_exit_2(cli("simulate", "--manoeuvre", "turning", "--out", target, "--force"))
    assert needle in err


def test_folder_missing_folder_and_file_as_parent(cli, tmp_path):
    (tmp_path / "afile").write_text("x")
    cases = [(tmp_path, "is a directory"), (tmp_path / "nope" / "t.csv", "does not exist"),
             (tmp_path / "afile" / "t.csv", "is not a folder")]
    for target, needle in cases:
        err = _one_line_exit_2(cli("simulate", "--manoeuvre", "turning", "--out", target))
        assert needle in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_fit_writes_both_outputs_or_neither(cli, tmp_path):
    tr = SAMPLES / "zigzag_10_10_starboard.csv"
    err = _one_line_exit_2(cli("fit", tr, "--set", "linear", "--out", tmp_path / "ok.json", "--csv",
                               "/nonexistent_dir/c.csv"))
    assert "/nonexistent_dir" in err and not (tmp_path / "ok.json").exists()
    r = cli("fit", tr, "--set", "linear", "--out", tmp_path / "ok.json", "--csv", tmp_path / "c.csv")
    assert r.returncode == 0 and (tmp_path / "ok.json").is_file() and (tmp_path / "c.csv").is_file()


def test_samples_refuses_before_writing_anything(cli, tmp_path):
    """A folder that holds only a manifest: without --force nothing is written (before: part of the
    set was written, then 'pass overwrite=True' in library wording)."""
    (tmp_path / "manifest.json").write_text("{}")
    err = _one_line_exit_2(cli("samples", "--out", tmp_path))
    assert "--force" in err and "overwrite=True" not in err
    assert [p.name for p in tmp_path.iterdir()] == ["manifest.json"]
    r = cli("samples", "--out", tmp_path, "--force")
    assert r.returncode == 0 and len(list(tmp_path.glob("*.csv"))) == 7


def test_a_failing_write_leaves_no_file_and_no_temporary(tmp_path, monkeypatch):
    """All or none, in-process: the third of four files cannot be written (a full disk): no target
    exists afterwards, no temporary file is left, the error says nothing was written."""
    from shipid.engine.errors import InputError
    from shipid.engine.io import output

    real = output._temp_copy
    calls = []

    def flaky(path, data):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(path, data)
    monkeypatch.setattr(output, "_temp_copy", flaky)
    items = [(tmp_path / f"f{i}.txt", f"content {i}") for i in range(4)]
    with pytest.raises(InputError, match="No space left on device; nothing was written"):
        output.write_files(items)
    assert list(tmp_path.iterdir()) == []


def test_divergence_in_the_first_step_is_reported_not_hidden(cli, tmp_path):
    """--rps 1e6 blows up at once: exit 3 with the divergence reason (before: 'track has 1 rows')."""
    r = cli("simulate", "--manoeuvre", "turning", "--rps", "1e6", "--out", tmp_path / "t.csv")
    assert r.returncode == 3 and "diverged" in r.stderr and "nothing written" in r.stderr
    assert not (tmp_path / "t.csv").exists()


def test_json_output_is_valid_json():
    """--json prints null for NaN / inf (Python's json would print NaN, which is not JSON)."""
    import numpy as np

    from shipid.engine.cli import json_ready

    doc = json.dumps(json_ready({"a": float("nan"), "b": [float("inf"), 1.0, np.float64(2.5)], "c": (np.int64(3),)}),
                     allow_nan=False)
    assert json.loads(doc) == {"a": None, "b": [None, 1.0, 2.5], "c": [3]}


def test_internal_errors_are_one_line_and_debug_shows_the_traceback(monkeypatch, capsys):
    from shipid.engine import cli

    def boom(args):
        raise RuntimeError("something broke")
    monkeypatch.setattr(cli, "cmd_metrics", boom)           # build_parser binds the command at call time
    assert cli.main(["metrics", "x.csv"]) == cli.EXIT_INTERNAL
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "internal error: RuntimeError: something broke" in err and "--debug" in err
    with pytest.raises(RuntimeError):
        cli.main(["metrics", "x.csv", "--debug"])


def test_written_files_are_readable_by_others(tmp_path):
    """Atomic writes go through a private temporary file; the result has ordinary permissions."""
    from shipid.engine.io.output import write_text

    p = write_text(tmp_path / "x.txt", "hello")
    assert Path(p).read_text() == "hello" and (os.stat(p).st_mode & 0o777) == 0o644
