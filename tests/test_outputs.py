"""Outputs are all or nothing: never merged into an earlier run's, replaced only with --force, and refused up front."""

import os
import signal
import subprocess
import sys
import time

import pytest

from xytable.cli import main
from xytable.report.output import OutputExistsError, check_output_dir, staged_output

CLI = [sys.executable, "-m", "xytable.cli"]
SHORT = ["--duration", "5.5", "--quiet"]  # the loop's run-in and a revolution


def _status(argv):
    """main's exit status, whether it returns it or argparse exits with it."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def _cli(argv, cwd):
    return subprocess.run([*CLI, *argv], capture_output=True, text=True, cwd=cwd, timeout=300)


def test_an_earlier_run_is_refused_then_replaced_as_a_whole_with_force(tmp_path):
    out = tmp_path / "out"
    assert _cli(["run", "circle", "--compensator", "nn", *SHORT, "--out", str(out)], tmp_path).returncode == 0
    assert (out / "fig09_friction.png").exists()  # the network's figure
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    again = _cli(["run", "circle", *SHORT, "--out", str(out)], tmp_path)
    assert again.returncode == 2
    assert f"--out {out} already holds {len(before)} entries" in again.stderr and "--force" in again.stderr
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before  # untouched
    forced = _cli(["run", "circle", *SHORT, "--out", str(out), "--force"], tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert not (out / "fig09_friction.png").exists()  # replaced, not merged: no stale figure of the nn run
    assert '"compensator": "none"' in (out / "metrics.json").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging or old directory left


@pytest.mark.parametrize(
    "command",
    [
        ["loop"],
        ["circular-test", "--radius", "0.1"],
        ["reproduce", "--circle-duration", "5.5"],
        ["compare", "--compensator", "none", "--duration", "5.5"],
        ["robustness", "--cases", "karnopp"],
    ],
)
def test_every_directory_command_refuses_a_non_empty_out_before_any_work(tmp_path, command):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("an earlier result\n")
    t0 = time.perf_counter()
    proc = _cli([*command, "--out", str(out), "--quiet"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "already holds 1 entry" in proc.stderr and str(out) in proc.stderr
    assert "Traceback" not in proc.stderr
    assert time.perf_counter() - t0 < 60  # refused, not run: reproduce alone takes minutes
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_force_replaces_only_what_xytable_wrote(tmp_path, monkeypatch):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work\n")
    proc = _cli(["run", "circle", *SHORT, "--out", str(mine), "--force"], tmp_path)
    assert proc.returncode == 2 and "was not written by xytable" in proc.stderr
    assert (mine / "thesis.tex").read_text() == "years of work\n"
    work = tmp_path / "work"
    work.mkdir()
    (work / ".xytable").write_text("")  # even if it says xytable wrote it: it holds the current directory
    (work / "sub").mkdir()
    proc = _cli(["run", "circle", *SHORT, "--out", "..", "--force"], work / "sub")
    assert proc.returncode == 2 and "holds the current or home directory" in proc.stderr
    assert sorted(p.name for p in work.iterdir()) == [".xytable", "sub"]


def test_a_file_output_is_refused_when_it_exists(tmp_path):
    weights = tmp_path / "nn.json"
    weights.write_text("{}")
    proc = _cli(["train", "--quick", "--out", str(weights)], tmp_path)
    assert proc.returncode == 2 and f"--out {weights} already exists" in proc.stderr
    assert weights.read_text() == "{}"
    video = tmp_path / "clip.mp4"
    video.write_bytes(b"old")
    proc = _cli(["video", "circle", "--duration", "0.5", "--out", str(video)], tmp_path)
    assert proc.returncode == 2 and f"--out {video} already exists" in proc.stderr
    assert video.read_bytes() == b"old"


@pytest.mark.parametrize(
    ("make", "out", "message"),
    [
        (lambda d: (d / "f").write_text(""), "f", "exists and is not a directory"),
        (lambda d: (d / "f").write_text(""), "f/sub", "cannot create or write in"),
        (lambda d: os.symlink(d / "nowhere", d / "link"), "link", "is a dangling symbolic link"),
        (lambda d: None, "a" * 300, "more than the filesystem's 255"),
        (lambda d: None, "", "is empty"),
    ],
)
def test_output_paths_that_cannot_be_are_refused_naming_the_path(tmp_path, make, out, message, capsys):
    make(tmp_path)
    assert _status(["run", "circle", "--duration", "2.5", "--out", str(tmp_path / out) if out else ""]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_an_unwritable_place_is_refused_even_for_root(tmp_path, capsys):
    """/proc takes no directories, whoever asks: a permission-bits check alone would let root through."""
    assert _status(["run", "circle", "--duration", "2.5", "--out", "/proc/xytable-out"]) == 2
    assert "--out /proc/xytable-out: cannot create or write in /proc" in capsys.readouterr().err
    if os.geteuid() != 0:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        assert _status(["run", "circle", "--duration", "2.5", "--out", str(locked / "out")]) == 2
        assert "cannot create or write in" in capsys.readouterr().err


def test_staging_leaves_nothing_on_failure_and_replaces_only_when_asked(tmp_path):
    out = tmp_path / "deep" / "out"
    with pytest.raises(RuntimeError), staged_output(out) as tmp:
        (tmp / "half.txt").write_text("half")
        raise RuntimeError("the run failed")
    assert list(tmp_path.iterdir()) == []  # not even the parents
    with staged_output(out) as tmp:
        (tmp / "a.txt").write_text("a")
    assert oct(out.stat().st_mode & 0o777) == oct(0o777 & ~_umask())  # as mkdir makes it, not mkdtemp's 0700
    with pytest.raises(OutputExistsError, match="already holds 2 entries"):  # a.txt and the marker
        check_output_dir(out)
    with staged_output(out, replace=True) as tmp:
        (tmp / "b.txt").write_text("b")
    assert sorted(p.name for p in out.iterdir()) == [".xytable", "b.txt"]
    assert sorted(p.name for p in out.parent.iterdir()) == ["out"]


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_sweep_resumes_its_own_directory_but_not_another(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('path.name = "circle"\nrun.duration_s = 5.5\n[sweep]\n"path.radius_m" = [0.05, 0.1]\n')
    out = tmp_path / "out"
    first = _cli(["sweep", str(spec), "--out", str(out), "--quiet"], tmp_path)
    assert first.returncode == 0 and "0 failed" in first.stdout, first.stdout + first.stderr
    again = _cli(["sweep", str(spec), "--out", str(out), "--quiet"], tmp_path)
    assert again.returncode == 0 and "2 from the cache" in again.stdout
    other = tmp_path / "other"
    other.mkdir()
    (other / "x").write_text("")
    refused = _cli(["sweep", str(spec), "--out", str(other), "--quiet"], tmp_path)
    assert refused.returncode == 2 and "already holds 1 entry" in refused.stderr


def test_sigterm_while_staging_a_streamed_run_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [*CLI, "run", "circle", "--duration", "400", "--stream", "--out", str(out)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any(p.name.startswith(".out.") for p in tmp_path.iterdir()):
        time.sleep(0.05)
    time.sleep(1.0)  # the record's file is being written
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert list(tmp_path.iterdir()) == []


def test_an_error_of_the_machines_is_status_1_with_the_path_and_no_traceback(tmp_path, monkeypatch, capsys):
    """A full disk while the outputs are written: the staging goes, the message names the file."""
    from xytable.report import save

    def full(path, *_a, **_k):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(save, "savez_blocks", full)
    out = tmp_path / "out"
    assert main(["run", "circle", "--duration", "5.5", "--plant", "analytic", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "No space left on device" in err and "trace.npz" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []

    def full_write(*_a, **_k):  # a write() that fills the disk names no file: the message names the output
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(save, "savez_blocks", full_write)
    assert main(["run", "circle", "--duration", "5.5", "--plant", "analytic", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert f"No space left on device: writing {out}; nothing was written" in err
    assert list(tmp_path.iterdir()) == []
