"""``xytable loop``: the cascade's margins, crossovers and step response per axis, from python-control."""

from __future__ import annotations

import argparse

from xytable.cli.common import Formatter, add_out_option, claim_out
from xytable.cli.plant_options import add_servo_options, gains_from
from xytable.report.output import staged_output


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "loop",
        help="the servo loop's margins, Bode, Nyquist and step response, beside the simulated step",
        formatter_class=Formatter,
        description="Writes loop.json (margins, crossovers, closed-loop poles and step figures per axis, the "
        "model's beside the simulated table's), bode.png, nyquist.png and step.png.  The loop is the sampled "
        "cascade with its exact one-sample delay; quantization and the amplifier limit are left out, and the "
        "simulated step (frictionless table, the chosen sensors) shows what they do.",
    )
    add_servo_options(p)
    add_out_option(p, "out/loop")
    p.set_defaults(func=cmd_loop)


def cmd_loop(args: argparse.Namespace) -> int:
    from xytable.analysis import loop  # python-control and matplotlib load only for this command
    from xytable.report import loop_figures

    params = gains_from(args)
    claim_out(args)
    with staged_output(args.out, replace=args.force) as tmp:
        names = loop_figures.write(params, tmp)
    doc = loop.analyse(params)
    for name, axis in doc["axes"].items():
        v, x = axis["velocity_loop"], axis["position_loop"]
        print(
            f"{name.upper()}: velocity loop crossover {_num(v['crossover_rad_s'], 'rad/s')}, "
            f"PM {_num(v['phase_margin_deg'], '°')}, GM {_num(v['gain_margin_db'], 'dB')}; position loop crossover "
            f"{_num(x['crossover_rad_s'], 'rad/s')}, PM {_num(x['phase_margin_deg'], '°')}; "
            f"{'stable' if axis['stable'] else 'UNSTABLE: a closed-loop pole lies outside the unit circle'}"
        )
    from xytable.report.loop import not_simulated

    why = not_simulated(params)
    if why is not None:
        print(f"the table's step is not simulated: {why}")
    print(f"wrote {', '.join(str(args.out / n) for n in names)}")
    return 0


def _num(value: float | None, unit: str) -> str:
    return "none" if value is None else f"{value:.3g}{'' if unit == '°' else ' '}{unit}"
