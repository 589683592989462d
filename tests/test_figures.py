"""The run figures show what matters: each is read back from its axes, not from its pixels."""

import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

import xytable
from xytable.control.nn_weights import load_weights
from xytable.report import plots
from xytable.report.figure_parts import caption_text

DIGEST = load_weights().digest


@pytest.fixture(scope="module")
def case():
    """Per path: none, nn, the model oracle and the frictionless floor, as reproduce runs them."""
    out = {}
    for path in ("circle", "steps"):
        runs = {c: xytable.run(path, compensator=c) for c in ("none", "nn", "model")}
        runs["floor"] = xytable.run(path, friction="frictionless")
        out[path] = runs
    return out


def _texts(fig):
    found = [t.get_text() for t in fig.texts]
    for ax in fig.get_axes():
        found += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
        legend = ax.get_legend()
        if legend is not None:
            found += [t.get_text() for t in legend.get_texts()]
        found += [t.get_text() for t in ax.texts]
    return [t for t in found if t]


def _check_common(fig, path):
    texts = _texts(fig)
    assert not [t for t in texts if re.search(r"\bum\b", t)], "micrometres are written µm"
    captions = [t.get_text() for t in fig.texts]
    assert any(c.startswith(f"{path} (") and "engine" in c for c in captions), "a caption names the scenario"


def _lower(fig):
    return fig.get_axes()[1]


def test_fig06_tells_none_and_nn_apart_by_the_error_friction_adds(case):
    runs = case["circle"]
    fig = plots.position_figure([runs["none"], runs["nn"]], "t", runs["floor"])
    _check_common(fig, "circle")
    ax, low = fig.get_axes()[:2]
    assert "µm" in low.get_ylabel() and "floor" in low.get_ylabel()
    run_in = runs["none"].run_in.s  # each line's own samples: a long run's lines are its envelope
    none, nn = (np.abs(line.get_ydata()[line.get_xdata() >= run_in]).max() for line in low.get_lines()[:2])
    assert none > 3 * nn  # the network's residual is a third of the uncompensated one, or less
    assert ax.child_axes and "reversal" in ax.child_axes[0].get_title()
    assert DIGEST in caption_text([runs["none"], runs["nn"]])
    plt.close(fig)


def test_fig07_draws_the_oracle_and_the_floor_and_keeps_its_legends_off_the_data(case):
    runs = case["circle"]
    fig = plots.trajectory_figure([runs["none"], runs["nn"], runs["model"], runs["floor"]], "t")
    _check_common(fig, "circle")
    fig.canvas.draw()
    left, right = fig.get_axes()[:2]
    assert right.get_title() == "radial error against angle"
    labels = [t.get_text() for t in right.get_legend().get_texts()]
    assert any(lab.startswith("model (oracle): G = ") for lab in labels)
    assert any(lab.startswith("floor: no friction: G = ") for lab in labels)
    for ax in (left, right):
        assert ax.get_legend().get_window_extent().y1 <= ax.get_window_extent().y0 + 1  # below the axes
    plt.close(fig)


def test_fig08_has_a_reversal_inset(case):
    runs = case["circle"]
    fig = plots.velocity_figure([runs["none"], runs["nn"]], "t")
    _check_common(fig, "circle")
    inset = fig.get_axes()[0].child_axes[0]
    lo, hi = inset.get_xlim()
    assert hi - lo == pytest.approx(2 * plots.INSET_HALF_S)
    v = runs["none"].trace.vel[:, 0]
    t = runs["none"].trace.t
    inside = (t >= lo) & (t <= hi)
    assert v[inside].min() < 0 < v[inside].max()  # the axis reverses inside the inset
    plt.close(fig)


@pytest.mark.parametrize("path", ["circle", "steps"])
def test_fig09_and_fig13_zoom_on_a_reversal_of_the_friction(case, path):
    run = case[path]["nn"]
    fig = plots.friction_figure(run, "t")
    _check_common(fig, path)
    inset = fig.get_axes()[0].child_axes[0]
    friction = inset.get_lines()[0].get_ydata()
    assert friction.min() < 0 < friction.max()  # the friction flips inside the inset
    assert len(inset.get_lines()) == 2  # and the network's output is drawn against it
    plt.close(fig)


def test_fig10_shows_the_settling_error_in_um(case):
    runs = case["steps"]
    fig = plots.position_figure([runs["none"], runs["nn"]], "t", runs["floor"])
    _check_common(fig, "steps")
    low = _lower(fig)
    assert low.get_yscale() == "symlog" and "µm" in low.get_ylabel()
    inset = fig.get_axes()[0].child_axes[0]
    lo, hi = inset.get_ylim()
    assert (hi - lo) < 1.0  # mm: the inset resolves the settled positions, hundreds of µm apart at most
    settled = [line.get_ydata()[-1] for line in inset.get_lines()[:2]]
    assert abs(settled[0] - settled[1]) > 0.02  # none and nn visibly apart there (> 20 µm)
    plt.close(fig)


def test_fig11_shows_the_contour_error_in_um_with_the_floor(case):
    runs = case["steps"]
    fig = plots.trajectory_figure([runs["none"], runs["nn"], runs["model"], runs["floor"]], "t")
    _check_common(fig, "steps")
    right = fig.get_axes()[1]
    assert right.get_yscale() == "symlog" and "µm" in right.get_ylabel()
    assert "floor: no friction" in [t.get_text() for t in right.get_legend().get_texts()]
    plt.close(fig)


def test_a_skipped_metric_is_said_on_the_figure():
    square = xytable.run("square", duration_s=6.0)  # a square has no circle metrics
    fig = plots.trajectory_figure([square], "t")
    notes = [t.get_text() for t in fig.get_axes()[1].texts]
    assert any(n.startswith("circle metrics skipped: ") for n in notes)
    plt.close(fig)
