"""Draws docs/estimators/polar.png and reversal.png, the figures of the README's "Seeing below the converters'
step": run ``python docs/estimators/make_figures.py`` from the repository's root."""

from pathlib import Path

from xytable import Params, run
from xytable.report.estimator_figures import polar_figure, reversal_figure

out = Path(__file__).parent


def P(servo):
    return Params().with_changes(controller=servo)


meas = run("circle", friction="karnopp", compensator="feedforward")
kal = run(
    "circle",
    params=P({"velocity_estimator": "kalman", "estimator_disturbance": True}),
    friction="karnopp",
    compensator="feedforward",
)
floor = run("circle", friction="frictionless")
polar_figure(
    [
        ("measured velocity, feedforward", meas),
        ("Kalman filter with its disturbance, feedforward", kal),
        ("measured velocity, frictionless (the paper's floor)", floor),
    ],
    out / "polar.png",
    "Default circle, Karnopp plant, the paper's sensors",
)
obs = run("circle", params=P({"velocity_estimator": "observer"}), friction="frictionless")
reversal_figure(obs, out / "reversal.png", "Frictionless default circle, the paper's sensors: the 25 Hz observer")
