"""Frames of a finished run: the MuJoCo table rendered offscreen, with the paths and a magnified error inset.

A frame is drawn from the run's trace at that sample: the carriages are put
where the simulation had them, the commanded path and the tool's trace so
far are added to the scene as line geoms, and PIL draws the label and the
inset on the image.  Rendering reads the trace and never steps the
simulation, so a run with video is the same run as one without.

The scene is rendered without shadows, reflections or multisampling: in
software OpenGL these cost several times the rest of the frame.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from xytable.analysis.metrics import fit_circle
from xytable.paths.families import CircleFamily
from xytable.physics.model import TOOL_SITE, renderer, scene_model
from xytable.sim.run import RunResult

PATH_RGBA = (0.85, 0.87, 0.9, 0.7)  # the commanded path
TRACE_RGB = (255, 214, 0)  # the tool's trace, in the scene and in the inset
TRACE_RGBA = (*tuple(c / 255 for c in TRACE_RGB), 1.0)
# Each line geom is a draw call, which software GL makes expensive (~20 us): the scene's trace gets one
# segment per 50 ms (40 per revolution of the default circle) and the commanded path 120.
TRACE_POINT_S = 0.05
PATH_SEGMENTS = 120
INSET_FRACTION = 0.35  # the inset's side, as a fraction of the frame height
NICE = (10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)


@dataclass(frozen=True)
class Panel:
    """One run as a video panel: its trace and the scale of its error inset.

    ``scale`` is, for a circle, the magnification N of the contour error (the
    inset shows deviations N times their size); for steps, the inset's full
    scale in m.
    """

    result: RunResult
    scale: float
    circle_fit: tuple[float, float, float, int] | None = None  # centre x, y, radius (m), first sample used

    @property
    def label(self) -> str:
        return f"{self.result.scenario}, compensator: {self.result.compensator}"


def steady_circle(result: RunResult) -> tuple[float, float, float, int]:
    """The least-squares circle of the path after the start-up (one period, or a quarter of a shorter run).

    The ballbar inset shows deviations from it, as ISO 230-4 does: the
    position loop's lag shrinks the circle by millimetres, which would hide
    the reversal glitches of tens of micrometres.
    """
    dt = result.params.controller.sample_s
    period = round(result.path.period_s / dt)
    first = min(period, len(result.trace.t_s) // 4)
    cx, cy, radius = fit_circle(result.trace.pos_m[first:])
    return cx, cy, radius, first


def nice_magnification(deviation_m: float, radius_m: float) -> int:
    """The largest round N that keeps a deviation ``deviation_m`` within half the inset's nominal radius."""
    if deviation_m <= 0:
        return NICE[-1]
    want = 0.5 * radius_m / deviation_m
    return max([n for n in NICE if n <= want] or [NICE[0]])


def radial_deviation(result: RunResult, fit: tuple[float, float, float, int]) -> np.ndarray:
    """Distance from the fitted circle (m), per sample from the fit's first (n - first,)."""
    cx, cy, radius, first = fit
    pos = result.trace.pos_m[first:]
    return np.hypot(pos[:, 0] - cx, pos[:, 1] - cy) - radius


class FrameRenderer:
    """Renders frames of one or more panels side by side; use as a context manager, so the GL context closes."""

    def __init__(self, panels: list[Panel], *, width: int, height: int, camera: str) -> None:
        self.panels = panels
        self.width, self.height, self.camera = width, height, camera
        self.model = scene_model()
        self.data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, self.data)
        self.tool_z = float(self.data.site(TOOL_SITE).xpos[2])
        n_points = 2 * max(  # trace + commanded path segments of one panel, with room to spare
            round(p.result.path.period_s / p.result.params.controller.sample_s) // self._stride(p) + 400 for p in panels
        )
        self._renderer = renderer(self.model, height, width, max_geom=self.model.ngeom + n_points)
        # the size asked, which a FreeTypeFont has as .size and the bitmap fallback (no FreeType) has not
        self._font_px = max(12, height // 30)
        self._font = ImageFont.load_default(size=self._font_px)
        self._small = ImageFont.load_default(size=max(10, height // 42))

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._renderer.close()

    def _stride(self, panel: Panel) -> int:
        dt = panel.result.params.controller.sample_s
        return max(1, round(TRACE_POINT_S / dt))

    def frame(self, t_s: float) -> np.ndarray:
        """The picture at simulated time ``t_s``: (height, width * panels, 3) uint8."""
        return np.concatenate([self._panel(p, t_s) for p in self.panels], axis=1)

    def _panel(self, panel: Panel, t_s: float) -> np.ndarray:
        tr = panel.result.trace
        dt = panel.result.params.controller.sample_s
        k = min(len(tr.t_s) - 1, max(0, round(t_s / dt)))
        m, d = self.model, self.data
        d.qpos[:] = tr.pos_m[k]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        r = self._renderer
        r.update_scene(d, camera=self.camera)
        scene = r.scene
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._polyline(scene, self._commanded(panel), PATH_RGBA, 1.5)
        # The trace of the last period: a whole revolution (or square), drawn over itself after the first.
        lo = max(0, k - round(panel.result.path.period_s / panel.result.params.controller.sample_s))
        self._polyline(scene, tr.pos_m[lo : k + 1 : self._stride(panel)], TRACE_RGBA, 3.0)
        image = Image.fromarray(r.render())
        draw = ImageDraw.Draw(image, "RGBA")
        draw.text((10, 8), f"t = {tr.t_s[k]:5.2f} s", fill=(255, 255, 255), font=self._font)
        draw.text((10, 8 + self._font_px + 4), panel.label, fill=(255, 255, 255), font=self._font)
        if panel.circle_fit is not None:
            self._polar_inset(draw, panel, k)
        else:
            self._error_inset(draw, panel, k)
        return np.asarray(image)

    def _commanded(self, panel: Panel) -> np.ndarray:
        ref = panel.result.trace.ref_m
        period = panel.result.path.period_s
        n = min(len(ref), round(period / panel.result.params.controller.sample_s) + 1)
        return ref[: n : max(1, n // PATH_SEGMENTS)]

    def _polyline(self, scene: mujoco.MjvScene, xy: np.ndarray, rgba: tuple[float, ...], width: float) -> None:
        if len(xy) < 2:
            return
        z = self.tool_z
        pts = np.column_stack([xy, np.full(len(xy), z)])
        rgba_arr = np.asarray(rgba, dtype=np.float32)
        eye, zeros = np.eye(3).ravel(), np.zeros(3)
        for a, b in itertools.pairwise(pts):
            if scene.ngeom >= scene.maxgeom:
                return
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, zeros, zeros, eye, rgba_arr)
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)
            scene.ngeom += 1

    def _inset_box(self, draw: ImageDraw.ImageDraw, title: str) -> tuple[int, int, int]:
        s = round(INSET_FRACTION * self.height)
        x0, y0 = self.width - s - 10, self.height - s - 10
        draw.rectangle((x0, y0, x0 + s, y0 + s), fill=(0, 0, 0, 150))
        draw.text((x0 + 6, y0 + 4), title, fill=(255, 255, 255), font=self._small)
        return x0, y0, s

    def _polar_inset(self, draw: ImageDraw.ImageDraw, panel: Panel, k: int) -> None:
        """Ballbar-style: the deviation from the steady circle, magnified ``panel.scale`` times."""
        x0, y0, s = self._inset_box(draw, f"contour error x{panel.scale:g}")
        cx, cy, r0 = x0 + s / 2, y0 + s / 2 + 6, s * 0.3
        assert panel.circle_fit is not None, "a circle's panel carries its fit (make_panels)"
        ccx, ccy, radius, first = panel.circle_fit
        px_per_m = panel.scale * r0 / radius
        ring = 100e-6  # the rings are the fitted circle +- 100 um
        for dr, colour in ((0.0, (200, 200, 200, 255)), (ring, (120, 120, 120, 255)), (-ring, (120, 120, 120, 255))):
            rr = r0 + dr * px_per_m
            if 1 < rr < s / 2:
                draw.ellipse((cx - rr, cy - rr, cx + rr, cy + rr), outline=colour)
        draw.text((x0 + 6, y0 + s - 16), "rings: +-100 um", fill=(200, 200, 200), font=self._small)
        pos = panel.result.trace.pos_m[first : k + 1]
        if len(pos) < 2:
            return
        pos = pos[:: max(1, len(pos) // 1500)]
        theta = np.arctan2(pos[:, 1] - ccy, pos[:, 0] - ccx)
        dev = np.hypot(pos[:, 0] - ccx, pos[:, 1] - ccy) - radius
        rr = np.clip(r0 + dev * px_per_m, 0.0, s / 2 - 4)
        pts = np.column_stack([cx + rr * np.cos(theta), cy - rr * np.sin(theta)])
        draw.line(pts.ravel().tolist(), fill=TRACE_RGB, width=2)

    def _error_inset(self, draw: ImageDraw.ImageDraw, panel: Panel, k: int) -> None:
        """Steps: each axis' position error over the last two seconds, X yellow and Y blue, clipped at +-scale."""
        full_m = panel.scale
        x0, y0, s = self._inset_box(draw, f"position error, +-{full_m * 1e6:.0f} um")
        tr, dt = panel.result.trace, panel.result.params.controller.sample_s
        window = round(2.0 / dt)
        lo = max(0, k + 1 - window)
        err = tr.ref_m[lo : k + 1] - tr.pos_m[lo : k + 1]
        top, bottom = y0 + 22, y0 + s - 6
        mid = (top + bottom) / 2
        draw.line((x0 + 4, mid, x0 + s - 4, mid), fill=(120, 120, 120))
        if len(err) < 2:
            return
        step = max(1, len(err) // 600)
        xs = x0 + 4 + (np.arange(0, len(err), step) + (window - len(err))) * (s - 8) / window
        for axis, colour in ((0, TRACE_RGB), (1, (90, 200, 255))):
            ys = mid - np.clip(err[::step, axis] / full_m, -1.0, 1.0) * (bottom - top) / 2
            draw.line(list(zip(xs.tolist(), ys.tolist(), strict=True)), fill=colour, width=2)


def frame_times(duration_s: float, fps: float) -> np.ndarray:
    """Times (s) of the frames of a clip: ``round(duration * fps)`` frames from 0."""
    n = max(1, round(duration_s * fps))
    return np.arange(n) / fps


def make_panels(results: list[RunResult]) -> list[Panel]:
    """The runs of one clip as panels, with one inset scale for all and, for a circle, each one's fit."""
    scale = inset_scale(results)
    return [Panel(r, scale, steady_circle(r) if _circle(r) else None) for r in results]


def _circle(r: RunResult) -> CircleFamily | None:
    return r.path.family(CircleFamily)


def inset_scale(results: list[RunResult]) -> float:
    """One inset scale for every panel, so that panels compare (see :class:`Panel`)."""
    circle = _circle(results[0])
    if circle is not None:
        worst = max(float(np.max(np.abs(radial_deviation(r, steady_circle(r))), initial=0.0)) for r in results)
        return nice_magnification(worst, circle.nominal_radius_m)
    # steps: a full scale twice the error the axes settle to, in round um; an axis has settled in the
    # second half of its dwell (a quarter period), as step_metrics measures it
    dwell_s = 0.25 * results[0].path.period_s
    settled = np.concatenate([np.abs(r.trace.ref_m - r.trace.pos_m)[_at_rest(r, dwell_s)] for r in results])
    typical_um = 2e6 * float(np.percentile(settled, 90)) if settled.size else 100.0
    return 1e-6 * min([n for n in NICE if n >= typical_um] or [NICE[-1]])


def _at_rest(result: RunResult, after_s: float) -> np.ndarray:
    """(n, 2) mask: the axis' reference has not changed for ``after_s``."""
    ref = result.trace.ref_m
    n = len(ref)
    since = np.zeros((n, 2))
    for axis in (0, 1):
        edges = np.flatnonzero(np.diff(ref[:, axis]) != 0) + 1
        last = np.zeros(n, dtype=int)
        last[edges] = edges
        since[:, axis] = np.arange(n) - np.maximum.accumulate(last)
    return since * result.params.controller.sample_s >= after_s
