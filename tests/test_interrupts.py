"""Ctrl-C and SIGTERM stop a run cleanly on both engines: exit 130 or 143, nothing written, no shifted trace."""

import os
import signal
import subprocess
import sys
import time

import pytest

RUN = [sys.executable, "-m", "xytable.cli", "run", "circle", "--duration", "500", "--max-samples", "2000000"]


def _interruptible() -> None:
    """In the child before exec: SIGINT as a terminal's foreground job has it.  A shell's background job (a
    CI runner's, say) starts with SIGINT ignored, which the child would inherit, and rightly keep."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cpu_s(pid: int) -> float:
    """CPU seconds the process has used (Linux /proc): a clock that a loaded machine does not shift."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _after_cpu(proc: subprocess.Popen, cpu_s: float, timeout_s: float = 120.0) -> None:
    """Wait until the process has used ``cpu_s`` of CPU: past its imports (about 2 s), stepping."""
    deadline = time.monotonic() + timeout_s
    while proc.poll() is None and time.monotonic() < deadline and _cpu_s(proc.pid) < cpu_s:
        time.sleep(0.02)


CASES = [  # each signal on each engine, at two moments (CPU seconds used) on the Python engine
    ("fast", signal.SIGINT, 130, 4.0),
    ("fast", signal.SIGTERM, 143, 5.0),
    ("python", signal.SIGINT, 130, 4.0),
    ("python", signal.SIGINT, 130, 6.0),
    ("python", signal.SIGTERM, 143, 4.0),
    ("python", signal.SIGTERM, 143, 6.0),
]


@pytest.mark.parametrize(("engine", "sig", "status", "delay_s"), CASES)
def test_a_signal_stops_a_run_with_its_status_and_writes_nothing(tmp_path, engine, sig, status, delay_s):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [*RUN, "--engine", engine, "--out", str(out)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_interruptible,
    )
    _after_cpu(proc, delay_s)  # while stepping, at several moments
    assert proc.poll() is None, "the run ended before the signal"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert "Traceback" not in err and "Exception ignored" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no out, no staging directory, no MUJOCO_LOG.TXT


SHIFT_CHECK = """
import signal, threading, numpy as np, xytable
threading.Timer(0.7, lambda: signal.raise_signal(signal.SIGINT)).start()
try:
    xytable.run("circle", duration_s=60.0, engine="python", metrics=False)
    print("finished")
except KeyboardInterrupt:
    print("interrupted")
a = xytable.run("circle", duration_s=1.0, engine="python", metrics=False).trace
b = xytable.run("circle", duration_s=1.0, engine="fast", metrics=False).trace
print("same" if np.array_equal(a.pos, b.pos) and np.isfinite(a.pos).all() else "shifted")
"""


def test_ctrl_c_in_the_api_raises_and_leaves_the_process_able_to_run_again():
    """The interrupt arrives while the Python engine's callback runs; it is raised after the chunk, the
    callback is uninstalled, and the next runs are whole and equal on both engines."""
    proc = subprocess.run(
        [sys.executable, "-c", SHIFT_CHECK], capture_output=True, text=True, timeout=300, preexec_fn=_interruptible
    )
    assert proc.stdout.split() == ["interrupted", "same"], proc.stderr
    assert "Exception ignored" not in proc.stderr


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (Linux /proc), children of children included."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    parents[int(entry)] = int(f.read().rsplit(")", 1)[1].split()[1])
            except OSError:
                continue
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - found
        found |= frontier
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_a_video_leaves_no_process_and_no_file(tmp_path, sig):
    """Finding 4: SIGTERM used to orphan ffmpeg and both render workers, holding 640 MB, and a .partial.mp4."""
    out = tmp_path / "clip.mp4"
    proc = subprocess.Popen(
        [*CLI_VIDEO, "--out", str(out)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "MUJOCO_GL": "osmesa"},
        preexec_fn=_interruptible,
    )
    deadline, children = time.monotonic() + 180, set()
    while time.monotonic() < deadline and proc.poll() is None:
        children = _descendants(proc.pid)
        if len(children) >= 2 and any(p.name.endswith(".partial.mp4") for p in tmp_path.iterdir()):
            break  # the render workers and ffmpeg are at work
        time.sleep(0.05)
    assert proc.poll() is None and children, "the video ended, or never started its workers"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == {signal.SIGTERM: 143, signal.SIGINT: 130}[sig], err
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in children):
        time.sleep(0.1)
    assert not [p for p in children if _alive(p)], "processes left behind"
    assert list(tmp_path.iterdir()) == []


CLI_VIDEO = [sys.executable, "-m", "xytable.cli", "video", "circle", "--duration", "20", "--fps", "30", "--quiet"]


IGNORED = """
import signal, sys, xytable
signal.signal(signal.SIGINT, signal.SIG_IGN)  # as a shell's background job starts
import threading
threading.Timer(0.5, lambda: signal.raise_signal(signal.SIGINT)).start()
r = xytable.run("circle", duration_s=8.0, metrics=False, engine=sys.argv[1])
print("finished", len(r.trace.t))
"""


@pytest.mark.parametrize("engine", ["fast", "python"])
def test_a_process_that_ignores_sigint_keeps_ignoring_it_while_stepping(engine):
    """nohup-style immunity is the shell's to give: the engines' deferral does not take it away."""
    proc = subprocess.run([sys.executable, "-c", IGNORED, engine], capture_output=True, text=True, timeout=300)
    assert proc.stdout.split() == ["finished", "32000"], proc.stderr


SIGNAL_IN_START = """
import multiprocessing, os, signal, time
os.environ["MUJOCO_GL"] = "osmesa"
from xytable.core import interrupts
from xytable.video import video

interrupts.install_sigterm()
spec = video.VideoSpec(duration_s=1.0, width=64, height=48, workers=2)
results = video.simulate(spec)
real = video._context(spec.backend)


class SignalInSecondStart:  # the real context, but SIGTERM arrives inside the second worker's start()
    def Pipe(self, duplex):
        return real.Pipe(duplex=duplex)

    def Process(self, **kw):
        p, start = real.Process(**kw), None
        start = p.start
        def start_and_signal():
            start()
            if len(multiprocessing.active_children()) == 2:
                signal.raise_signal(signal.SIGTERM)
        p.start = start_and_signal
        return p


video._context = lambda backend: SignalInSecondStart()
try:
    next(video.frames(results, spec))
except interrupts.Terminated:
    print("terminated")
deadline = time.monotonic() + 10
while multiprocessing.active_children() and time.monotonic() < deadline:
    time.sleep(0.05)
print("left", len(multiprocessing.active_children()))
"""


def test_a_signal_while_the_render_workers_start_leaves_none_of_them():
    """A SIGTERM raised inside a worker's start() used to leave that worker unjoined, blocked on its pipe with the
    command's stdout held, so the command never ended (CI caught it once in about forty runs)."""
    proc = subprocess.run([sys.executable, "-c", SIGNAL_IN_START], capture_output=True, text=True, timeout=120)
    assert proc.stdout.split() == ["terminated", "left", "0"], proc.stderr


SIGNAL_BETWEEN_FRAMES = """
import os, sys
os.environ["MUJOCO_GL"] = "osmesa"
from xytable.core import interrupts
from xytable.video import video

real_frames = video.frames


class StopsAfterTwoFrames:  # SIGTERM lands in encode's own code, between frames, not inside the generator
    def __init__(self, *args):
        self.inner, self.n = real_frames(*args), 0

    def __iter__(self):
        return self

    def __next__(self):
        self.n += 1
        if self.n == 3:
            raise interrupts.Terminated("terminated by signal 15")
        return next(self.inner)

    def close(self):
        self.inner.close()


video.frames = StopsAfterTwoFrames
try:
    video.make_video(video.VideoSpec(duration_s=4.0, workers=2), sys.argv[1])
except interrupts.Terminated:
    print("terminated", os.path.exists(sys.argv[1]))
"""


def test_a_signal_between_frames_ends_the_workers_before_waiting_for_ffmpeg(tmp_path):
    """Forked after ffmpeg, the workers hold its stdin: they must end before ffmpeg is waited for, or all three wait
    on each other (a SIGTERM between frames left the command, ffmpeg and both workers asleep)."""
    out = tmp_path / "clip.mp4"
    proc = subprocess.run(
        [sys.executable, "-c", SIGNAL_BETWEEN_FRAMES, str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.stdout.split() == ["terminated", "False"], proc.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("name", "status"), [("KeyboardInterrupt", 130), ("Terminated", 143)])
def test_a_signal_inside_a_c_extensions_import_is_still_the_signal(monkeypatch, capsys, name, status):
    """pybind11 (MuJoCo's) turns a Ctrl-C during its module's init into "ImportError: initialization failed"
    raised from it: the command ends as interrupted, not as a bug (a fresh-clone run caught this at 0.8 s)."""
    from xytable.cli import app
    from xytable.core import interrupts

    signalled = KeyboardInterrupt if name == "KeyboardInterrupt" else interrupts.Terminated

    def importing(argv):
        try:
            raise signalled()
        except BaseException as exc:
            raise ImportError("initialization failed") from exc

    monkeypatch.setattr(app, "_run", importing)
    assert app.dispatch(["run", "circle"]) == status
    assert capsys.readouterr().err.strip() in (
        "xytable: interrupted; nothing was written",
        "xytable: terminated; nothing was written",
    )
