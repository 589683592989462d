"""``xytable video``: a clip of a run, rendered offscreen (OSMesa by default, EGL on request).

The runs are simulated first, exactly as without video; frames at the video
rate are then drawn from their traces (:mod:`xytable.video.render`) by worker
processes, one per core, each with its own GL context, and encoded in frame
order as they arrive: H.264 MP4 through the ffmpeg that imageio-ffmpeg
ships, or GIF through Pillow.  The clip is written to a temporary file and
renamed into place at the end, so a failure leaves no partial file.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import dataclasses
import multiprocessing
import os
import signal
import subprocess
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from xytable.batch import default_workers
from xytable.control.nn_weights import NNWeights
from xytable.core import interrupts
from xytable.core.atomic import atomic_path
from xytable.core.budget import check_memory, check_workers
from xytable.core.progress import bar
from xytable.core.validate import InputError, MachineError
from xytable.report.output import check_output_file
from xytable.sim.laws import weights_for
from xytable.sim.result import RunResult
from xytable.sim.scenario import Scenario

BACKENDS = ("osmesa", "egl")
FORMATS = (".mp4", ".gif")
# Pillow keeps every frame of a GIF until the file is written: 1 B a pixel quantized, and as much again while it
# writes (measured: 1.94 B a pixel at the peak, 150 frames of 1280x480).  An MP4 is streamed to ffmpeg instead.
GIF_BYTES_PER_PIXEL = 2.0


class RenderError(MachineError):
    """Rendering failed while it ran: a render worker died, or ffmpeg did."""


class VideoError(InputError, RuntimeError):
    """The video cannot be made: a missing backend, bad settings, a failed encoder."""


@dataclass(frozen=True)
class VideoSpec:
    """What to film and how: sizes in pixels per panel, ``fps`` frames per second."""

    scenario: Any = "circle"  # a path name, or a Scenario whose compensator each panel replaces
    compensators: tuple[str, ...] = ("none",)
    duration_s: float | None = None  # with a path name; a Scenario has its own
    fps: float = 30.0
    width: int = 640
    height: int = 480
    camera: str | None = None  # default: the path's own (overview for the circle, closeup for the steps)
    backend: str = "osmesa"
    workers: int | None = None


def check_backend(backend: str) -> None:
    """Refuse an unknown backend or one whose library is missing, before anything is simulated or written."""
    if backend not in BACKENDS:
        raise VideoError(f"unknown GL backend {backend!r}: choose osmesa or egl")
    library = {"osmesa": "OSMesa", "egl": "EGL"}[backend]
    if ctypes.util.find_library(library) is None:
        hint = "apt-get install libosmesa6" if backend == "osmesa" else "apt-get install libegl1 (and a GPU driver)"
        raise VideoError(f"cannot render offscreen: the {library} library is not installed ({hint})")


def _check(spec: VideoSpec, out: Path) -> None:
    if out.suffix.lower() not in FORMATS:
        raise VideoError(f"output {out} must end in .mp4 or .gif")
    if not (isinstance(spec.fps, (int, float)) and 1 <= spec.fps <= 120):
        raise VideoError(f"fps must be between 1 and 120, got {spec.fps!r}")
    for name, value in (("width", spec.width), ("height", spec.height)):
        if not isinstance(value, int) or not 64 <= value <= 1920 or value % 2:
            raise VideoError(f"{name} must be an even number of pixels in 64..1920 (H.264 needs even), got {value!r}")
    if spec.workers is not None and (
        isinstance(spec.workers, bool) or not isinstance(spec.workers, int) or spec.workers < 1
    ):
        raise VideoError(f"workers must be a positive integer, got {spec.workers!r}")
    if spec.workers is not None:
        check_workers(spec.workers, option="workers")
    if spec.height > 1080:
        raise VideoError(f"height must be at most 1080 (the scene's offscreen buffer), got {spec.height}")
    check_backend(spec.backend)
    if out.suffix.lower() == ".gif":
        _check_gif_memory(spec)


def _check_gif_memory(spec: VideoSpec) -> None:
    """Refuse a GIF whose frames would not fit in memory, before anything is simulated."""
    n_frames = max(1, round(base_scenario(spec).duration * spec.fps))
    width = spec.width * len(spec.compensators)
    check_memory(
        n_frames * width * spec.height * GIF_BYTES_PER_PIXEL,
        what=f"a GIF of {n_frames:,} frames of {width}x{spec.height} pixels (Pillow holds every frame until it writes)",
        advice="write an .mp4, which is streamed, or shorten the clip, lower --fps or --size",
    )


def base_scenario(spec: VideoSpec) -> Scenario:
    """What every panel shares: the spec's Scenario, or its path name's with its duration."""
    if isinstance(spec.scenario, Scenario):
        if spec.duration_s is not None:
            raise VideoError("duration_s goes with a path name; a Scenario has its own (run.duration_s)")
        return spec.scenario
    return Scenario.from_names(spec.scenario, duration_s=spec.duration_s, metrics=False)


def simulate(spec: VideoSpec, weights: NNWeights | None = None) -> list[RunResult]:
    """The runs to film, one per compensator: the same runs, and so the same traces, as ``xytable run``."""
    from xytable.sim.run import run  # the engines: once the command line has been read

    base = base_scenario(spec)
    panels = [
        dataclasses.replace(base, compensator=(c, c), weights=weights_for(c, weights), metrics=False)
        for c in spec.compensators
    ]
    return [run(s) for s in panels]


# ---------------------------------------------------------------- workers


def _render_worker(conn: Any, panels: list[Any], spec: VideoSpec, times: list[float], parent: int) -> None:
    """Render frames ``times`` (s) of ``panels`` and send each as raw RGB bytes; an error is sent as text.

    The parent ends the workers: SIGTERM (its ``terminate``) kills one at once, and Ctrl-C, which the terminal
    sends the whole group, is left to the parent.  A forked worker would otherwise keep the parent's handlers,
    and one forked while signals were deferred would only note its SIGTERM."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    interrupts.die_with_parent(parent)
    try:
        from xytable.video.render import FrameRenderer

        camera = spec.camera or base_scenario(spec).path.camera
        with FrameRenderer(panels, width=spec.width, height=spec.height, camera=camera) as renderer:
            for t in times:
                conn.send_bytes(renderer.frame(t).tobytes())
    except Exception as exc:  # the parent turns this into a VideoError
        conn.send_bytes(f"{type(exc).__name__}: {exc}".encode())
    finally:
        conn.close()


def _context(backend: str) -> Any:
    """Fork where this process already has MuJoCo on ``backend`` and has not rendered itself (a GL context does
    not survive a fork: the child hangs in its first GL call); otherwise spawn with it selected."""
    from xytable.physics.model import has_rendered

    forkable = "fork" in multiprocessing.get_all_start_methods() and not has_rendered()
    if forkable and os.environ.get("MUJOCO_GL", "") == backend:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


@contextlib.contextmanager
def _gl_env(backend: str) -> Iterator[None]:
    """Spawned workers read MUJOCO_GL (and PyOpenGL its platform) at import: set them while they start."""
    saved = {k: os.environ.get(k) for k in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    os.environ["MUJOCO_GL"] = os.environ["PYOPENGL_PLATFORM"] = backend
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def frames(results: list[RunResult], spec: VideoSpec) -> Iterator[np.ndarray]:
    """Every frame of the clip in order, (height, width * panels, 3) uint8, rendered by worker processes."""
    from xytable.video.render import frame_times, make_panels

    panels = make_panels(results)  # once here, not in every worker
    times = frame_times(results[0].duration_s, spec.fps).tolist()
    n_workers = max(1, min(spec.workers or default_workers(), len(times)))
    ctx = _context(spec.backend)
    shape = (spec.height, spec.width * len(results), 3)
    pipes, procs, received = [], [], 0
    try:
        # A signal while a worker forks waits until it is in ``procs``: one raised inside Process.start() left
        # a worker nobody joined, blocked on its pipe with the parent's stdout held, so the command never ended.
        with _gl_env(spec.backend), interrupts.deferred():
            for w in range(n_workers):  # worker w renders frames w, w + n, ...: the parent reads them in order
                parent, child = ctx.Pipe(duplex=False)
                pipes.append(parent)
                proc = ctx.Process(
                    target=_render_worker, args=(child, panels, spec, times[w::n_workers], os.getpid()), daemon=True
                )
                proc.start()
                procs.append(proc)
                child.close()
        for i in range(len(times)):
            conn = pipes[i % n_workers]
            try:
                message = conn.recv_bytes()
            except EOFError:
                raise RenderError(f"a render worker stopped at frame {i}") from None
            if len(message) != int(np.prod(shape)):
                raise RenderError(f"rendering failed: {message.decode(errors='replace').strip()}")
            yield np.frombuffer(message, dtype=np.uint8).reshape(shape)
            received += 1
    finally:
        for c in pipes:  # first, so that a worker still sending (the parent stopped early) gets EPIPE and ends
            c.close()
        for p in procs:  # a worker forked after another holds that one's read end too: then only terminate ends it
            p.join(timeout=5 if received == len(times) else 0.5)
            if p.is_alive():
                p.terminate()
                p.join(timeout=5)


# ---------------------------------------------------------------- encoding


def _ffmpeg(tmp: Path, *, fps: float, size: tuple[int, int]) -> subprocess.Popen:
    """imageio-ffmpeg's ffmpeg reading raw RGB frames on stdin, H.264 out; its own process group (Ctrl-C is the
    parent's to handle), killed with the parent even by SIGKILL."""
    import imageio_ffmpeg

    parent = os.getpid()
    cmd = [
        imageio_ffmpeg.get_ffmpeg_exe(),
        "-y",
        "-v",
        "error",
        "-f",
        "rawvideo",
        "-vcodec",
        "rawvideo",
        "-s",
        f"{size[0]}x{size[1]}",
        "-pix_fmt",
        "rgb24",
        "-r",
        str(Fraction(fps).limit_denominator()),
        "-i",
        "-",
        "-an",
        "-vcodec",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        "-preset",
        "veryfast",
        "-crf",
        "20",
        "-movflags",
        "+faststart",
        str(tmp),
    ]

    def child() -> None:
        os.setpgrp()
        interrupts.die_with_parent(parent)

    return subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, preexec_fn=child)


def _mp4(frame_iter: Iterator[np.ndarray], tmp: Path, *, fps: float, size: tuple[int, int], progress: Any) -> None:
    proc = _ffmpeg(tmp, fps=fps, size=size)
    done = False
    try:
        for frame in frame_iter:
            proc.stdin.write(np.ascontiguousarray(frame).tobytes())  # type: ignore[union-attr]
            progress.update(1)
        done = True
    finally:
        # The render workers end first: forked after ffmpeg, they hold its stdin, which must reach EOF
        # before ffmpeg ends (a SIGTERM here once left all three waiting).
        getattr(frame_iter, "close", lambda: None)()
        with contextlib.suppress(BrokenPipeError):
            proc.stdin.close()  # type: ignore[union-attr]
        if not done:
            proc.kill()
        proc.wait()  # ffmpeg has finished with the file before it is renamed or removed
    if proc.returncode != 0:
        raise RenderError(f"ffmpeg failed with status {proc.returncode} writing {tmp.name} (its message is above)")


def _gif(frame_iter: Iterator[np.ndarray], tmp: Path, *, fps: float, progress: Any) -> None:
    from PIL import Image

    images = []
    for frame in frame_iter:
        images.append(Image.fromarray(frame).quantize(colors=128, method=Image.Quantize.MEDIANCUT))
        progress.update(1)
    images[0].save(tmp, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)


def encode(frame_iter: Iterator[np.ndarray], n_frames: int, out: Path, *, fps: float, size: tuple[int, int]) -> None:
    """Write the frames to ``out`` (.mp4: H.264 yuv420p; .gif) through a temporary file renamed at the end."""
    progress = bar(total=n_frames, desc=f"rendering {out.name}", unit="frame")
    try:
        with atomic_path(out, tag="partial", output=True) as tmp:
            if out.suffix.lower() == ".mp4":
                _mp4(frame_iter, tmp, fps=fps, size=size, progress=progress)
            else:
                _gif(frame_iter, tmp, fps=fps, progress=progress)
    finally:
        progress.close()


def make_video(
    spec: VideoSpec, out: Path | str, *, weights: NNWeights | None = None, replace: bool = False
) -> list[RunResult]:
    """Simulate, render and encode ``spec`` to ``out``; returns the runs filmed.  An existing ``out`` is
    refused before anything runs, unless ``replace``."""
    out = Path(out)
    _check(spec, out)
    try:
        check_output_file(out, replace=replace)
    except InputError as exc:
        raise VideoError(str(exc)) from None
    results = simulate(spec, weights)
    from xytable.video.render import frame_times

    n = len(frame_times(results[0].duration_s, spec.fps))
    out.parent.mkdir(parents=True, exist_ok=True)
    encode(frames(results, spec), n, out, fps=spec.fps, size=(spec.width * len(results), spec.height))
    return results


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise VideoError(f"size must be WIDTHxHEIGHT in pixels, e.g. 640x480, got {text!r}") from None
    if not (64 <= w <= 1920 and 64 <= h <= 1080 and w % 2 == h % 2 == 0):
        raise VideoError(
            f"size {text}: width and height must be even numbers of pixels (H.264 needs even), the width "
            "in 64..1920 and the height in 64..1080 (the scene's offscreen buffer)"
        )
    return w, h


def parse_compensators(text: str, known: Sequence[str]) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(","))
    for n in names:
        if n not in known:
            raise VideoError(f"unknown compensator {n!r}: choose from {', '.join(known)}")
    if len(set(names)) != len(names) or not 1 <= len(names) <= 3:
        raise VideoError(f"compare one to three different compensators, got {text!r}")
    return names
