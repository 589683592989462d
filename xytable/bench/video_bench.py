"""``xytable bench --video``: the wall time of a clip, simulate, render and encode."""

from __future__ import annotations

import functools
import statistics
from typing import Any

from xytable.bench.bench import timer

VIDEO_TARGET_S = 12.0  # a 10 s clip at 30 fps, 640x480


def video_bench(*, duration_s: float = 10.0, fps: float = 30.0, rounds: int = 1) -> dict[str, Any]:
    """Wall time of ``xytable video circle`` end to end (simulate, render, encode), median of ``rounds``."""
    import tempfile
    from pathlib import Path

    from xytable.video.video import VideoSpec, make_video

    spec = VideoSpec("circle", ("nn",), duration_s=duration_s, fps=fps)
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(rounds):
            walls.append(timer(functools.partial(make_video, spec, Path(tmp) / f"bench{i}.mp4")))
    wall = statistics.median(walls)
    return {
        "clip_s": duration_s,
        "fps": fps,
        "size": f"{spec.width}x{spec.height}",
        "wall_s": wall,
        "ms_per_frame": 1e3 * wall / round(duration_s * fps),
        "target_wall_s": VIDEO_TARGET_S if duration_s == 10.0 and fps == 30.0 else None,
    }
