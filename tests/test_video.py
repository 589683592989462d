"""Offscreen videos: decoded back with ffmpeg, checked frame by frame; and the missing-backend error."""

import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest
from numpy.testing import assert_array_equal
from PIL import Image

import xytable
from xytable.cli import main
from xytable.video import video
from xytable.video.render import TRACE_RGB


def pixels_near(frame, rgb, tol=40):
    """How many pixels of ``frame`` (h, w, 3) are within ``tol`` of ``rgb``: the trace's footprint."""
    return int(np.sum(np.all(np.abs(frame.astype(int) - np.asarray(rgb)) <= tol, axis=-1)))


def _decode(path):
    frames = imageio_ffmpeg.read_frames(str(path))
    meta = next(frames)
    w, h = meta["size"]
    return meta, [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in frames]


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    out = tmp_path_factory.mktemp("video") / "circle.mp4"
    assert main(["video", "circle", "--duration", "2", "--compensator", "nn", "--out", str(out)]) == 0
    return out


def test_clip_is_h264_with_duration_times_fps_frames(clip):
    meta, frames = _decode(clip)
    assert meta["codec"] == "h264"
    assert meta["size"] == (640, 480)
    assert meta["fps"] == 30.0
    assert abs(len(frames) - 60) <= 2


def test_frames_are_not_blank_and_the_trace_grows(clip):
    _, frames = _decode(clip)
    middle = frames[len(frames) // 2]
    assert middle.std() > 20  # a picture, not a flat fill
    first, last = pixels_near(frames[0], TRACE_RGB), pixels_near(frames[-1], TRACE_RGB)
    assert first < 50 < pixels_near(middle, TRACE_RGB) < last  # the yellow trace appears and grows


def test_video_runs_are_the_runs_without_video(tmp_path):
    spec = video.VideoSpec("steps", ("none", "nn"), duration_s=0.5, fps=10, width=320, height=240)
    filmed = video.make_video(spec, tmp_path / "s.mp4")
    for r in filmed:
        plain = xytable.run("steps", compensator=r.compensator, duration_s=0.5, metrics=False)
        assert_array_equal(r.trace.pos, plain.trace.pos)
    meta, frames = _decode(tmp_path / "s.mp4")
    assert meta["size"] == (640, 240) and len(frames) == 5  # two panels side by side


def test_gif_output(tmp_path):
    spec = video.VideoSpec("circle", ("model",), duration_s=0.4, fps=10, width=160, height=120, workers=1)
    video.make_video(spec, tmp_path / "c.gif")
    with Image.open(tmp_path / "c.gif") as gif:
        assert gif.size == (160, 120) and gif.n_frames == 4
        assert gif.info["duration"] == 100


def test_missing_osmesa_is_a_clear_error_and_writes_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(video.ctypes.util, "find_library", lambda name: None)
    out = tmp_path / "v.mp4"
    assert main(["video", "circle", "--duration", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "OSMesa" in err and "apt-get install libosmesa6" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--out", "v.avi"], "v.avi"),
        (["--size", "641x480", "--out", "v.mp4"], "641"),
        (["--size", "big", "--out", "v.mp4"], "big"),
        (["--fps", "500", "--out", "v.mp4"], "500"),
        (["--compare", "none,magic", "--out", "v.mp4"], "magic"),
        (["--gl", "glx", "--out", "v.mp4"], "glx"),
        (["--workers", "0", "--out", "v.mp4"], "workers"),
    ],
)
def test_bad_video_options_exit_2_and_write_nothing(tmp_path, capsys, monkeypatch, argv, named):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["video", "circle", "--duration", "0.2", *argv]))
    assert exc.value.code == 2
    assert named in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_failing_render_leaves_no_partial_file(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("GL context lost")
        yield

    monkeypatch.setattr(video, "frames", broken)
    spec = video.VideoSpec("circle", ("none",), duration_s=0.2, fps=10, width=160, height=120)
    with pytest.raises(RuntimeError, match="GL context lost"):
        video.make_video(spec, tmp_path / "v.mp4")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(video.ctypes.util.find_library("EGL") is None, reason="no libEGL on this machine")
def test_egl_on_request(tmp_path):
    """--gl egl renders in spawned workers with MuJoCo on EGL, whatever this process uses."""
    out = tmp_path / "egl.mp4"
    assert main(["video", "steps", "--gl", "egl", "--duration", "0.3", "--fps", "10", "--out", str(out)]) == 0
    meta, frames = _decode(out)
    assert meta["size"] == (640, 480) and len(frames) == 3
    assert frames[-1].std() > 20


def test_a_video_after_rendering_in_process_does_not_hang(tmp_path):
    """A GL context does not survive a fork: after the env has rendered here, the render workers are spawned
    (forked ones hung in their first GL call, and the suite with them)."""
    code = (
        "import numpy as np, xytable.envs as E\n"
        "env = E.XYTableEnv(duration_s=0.01, render_mode='rgb_array', render_size=(48, 64))\n"
        "env.reset(seed=0); assert env.render().std() > 0; env.close()\n"
        "from xytable.cli import main\n"
        f"raise SystemExit(main(['video', 'circle', '--duration', '0.2', '--size', '160x120', '--out', "
        f"{str(tmp_path / 'v.mp4')!r}]))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "v.mp4").stat().st_size > 1000
