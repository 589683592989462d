"""Bounded everywhere, the signals: right to the last instant, quiet from the first, and no process left.

The commands run as processes here, as a terminal runs them (SIGINT at its default), so that each signal
arrives as a user's or a supervisor's would.
"""

import signal
import subprocess
import sys
import time

import pytest
from test_interrupts import _alive, _cpu_s, _descendants  # tests/ is on the path: the helpers are that file's

from xytable.cli import main

# ---------------------------------------------------------------- signals right to the last instant

INTERRUPTIBLE = {"preexec_fn": lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)}
AFTER_RENAME = """
import os, signal, sys
from xytable.report import output
from xytable.core import atomic
from xytable.cli import main
swap, replace = output._swap_in, atomic.os.replace
def late_swap(*a, **k):
    swap(*a, **k)
    os.kill(os.getpid(), getattr(signal, sys.argv[1]))
def late_replace(src, dst):
    replace(src, dst)
    if str(dst).endswith(".mp4"):
        os.kill(os.getpid(), getattr(signal, sys.argv[1]))
output._swap_in = late_swap
atomic.os.replace = late_replace
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize(
    "argv",
    [["run", "circle", "--duration", "6", "--out", "o"], ["video", "circle", "--duration", "0.5", "--out", "o.mp4"]],
)
def test_a_signal_once_the_output_is_in_place_exits_0_and_keeps_it(tmp_path, sig, argv):
    proc = subprocess.run(
        [sys.executable, "-c", AFTER_RENAME, sig, *argv, "--quiet"],
        cwd=tmp_path,
        text=True,
        capture_output=True,
        timeout=300,
        **INTERRUPTIBLE,
    )
    assert proc.returncode == 0, proc.stderr
    assert f"{sig} arrived after" in proc.stderr and "it is complete" in proc.stderr
    assert "nothing was written" not in proc.stderr
    out = tmp_path / argv[-1]
    assert (out / "metrics.json").is_file() if out.suffix != ".mp4" else out.stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == [argv[-1]]


@pytest.mark.parametrize("cpu_s", [0.3, 0.8, 1.5])
def test_ctrl_c_while_the_command_imports_exits_130_quietly(tmp_path, cpu_s):
    """Past the interpreter's own start (about 0.05 s of CPU, before xytable's code runs), during the imports
    (about 2 s of CPU: numpy, MuJoCo, numba)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "xytable.cli", "run", "circle", "--out", "o", "--quiet"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        text=True,
        **INTERRUPTIBLE,
    )
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline and _cpu_s(proc.pid) < cpu_s:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip() == "xytable: interrupted; nothing was written"
    assert list(tmp_path.iterdir()) == []


def test_sigkill_of_video_takes_its_render_workers_and_ffmpeg_with_it(tmp_path):
    """As the OOM killer does: no handler runs, so the children must watch their parent themselves."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "xytable.cli", "video", "circle", "--duration", "20", "--out", "v.mp4", "--quiet"],
        cwd=tmp_path,
        stderr=subprocess.DEVNULL,
        **INTERRUPTIBLE,
    )
    deadline, children = time.monotonic() + 180, set()
    while time.monotonic() < deadline and proc.poll() is None and len(children) < 3:
        children = _descendants(proc.pid)  # two render workers and ffmpeg
        time.sleep(0.05)
    assert len(children) >= 3, "the video never started its workers and ffmpeg"
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in children):
        time.sleep(0.1)
    assert not [p for p in children if _alive(p)], "processes left behind"


def test_a_command_in_process_leaves_the_signal_handlers_as_it_found_them(tmp_path):
    """Once an output is in place the command only notes signals; after it, the handlers are those the command
    line keeps (SIGTERM raising, from the first command on), not its noting ones."""
    argv = ["run", "circle", "--duration", "6", "--plant", "analytic", "--quiet", "--out"]
    assert main([*argv, str(tmp_path / "a")]) == 0
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main([*argv, str(tmp_path / "b")]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_library_caller_keeps_its_signal_handlers_after_an_output(tmp_path):
    """Only the command line ends at its output; save_run and staged_output from Python give the handlers back."""
    from xytable.report.output import staged_output

    before = signal.getsignal(signal.SIGINT)
    with staged_output(tmp_path / "o") as tmp:
        (tmp / "a.txt").write_text("a")
    assert signal.getsignal(signal.SIGINT) is before
    with pytest.raises(KeyboardInterrupt):
        signal.raise_signal(signal.SIGINT)
