"""``xytable loop``: the cascade's margins, crossovers and step response per axis, from python-control."""

from __future__ import annotations

import argparse

from xytable.cli.common import Formatter, UsageError, add_out_option, claim_out
from xytable.cli.plant_options import add_servo_options, gains_from
from xytable.core.validate import InputError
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
    g = p.add_argument_group("the compliant table (its axial mode in the loop)")
    g.add_argument(
        "--plant", choices=("mujoco", "compliant"), default="mujoco", help="the rigid table, or the compliant one too"
    )
    g.add_argument("--drive", default="preloaded", help="the compliant table's drive (its play is left out: linear)")
    g.add_argument("--feedback", choices=("semi-closed", "closed"), default="semi-closed", help="its position loop")
    add_out_option(p, "out/loop")
    p.set_defaults(func=cmd_loop)


def cmd_loop(args: argparse.Namespace) -> int:
    from xytable.analysis import loop  # python-control and matplotlib load only for this command
    from xytable.report import loop_figures

    params = gains_from(args)
    drive = _drive(args)
    claim_out(args)
    with staged_output(args.out, replace=args.force) as tmp:
        names = loop_figures.write(params, tmp, drive)
    doc = loop.analyse(params)
    for name, axis in doc["axes"].items():
        v, x = axis["velocity_loop"], axis["position_loop"]
        print(
            f"{name.upper()}: velocity loop crossover {_num(v['crossover_rad_s'], 'rad/s')}, "
            f"PM {_num(v['phase_margin_deg'], '°')}, GM {_num(v['gain_margin_db'], 'dB')}; position loop crossover "
            f"{_num(x['crossover_rad_s'], 'rad/s')}, PM {_num(x['phase_margin_deg'], '°')}; "
            f"{'stable' if axis['stable'] else 'UNSTABLE: a closed-loop pole lies outside the unit circle'}"
        )
    if drive is not None:
        from xytable.analysis.loop_drive import analyse_drive

        for name, a in analyse_drive(params, *drive)["axes"].items():
            gain, rigid = a["velocity_loop_gain_at_resonance_db"], a["rigid_velocity_loop_gain_at_resonance_db"]
            print(
                f"{name.upper()} on the compliant table: mode {a['resonance_hz']:.0f} Hz (antiresonance "
                f"{a['antiresonance_hz']:.0f} Hz), velocity loop there {gain:.1f} dB (rigid {rigid:.1f} dB), "
                f"GM {_num(a['velocity_loop']['gain_margin_db'], 'dB')}; "
                f"{'stable' if a['stable'] else 'UNSTABLE: the mode is excited'}"
            )
    from xytable.report.loop import not_simulated

    why = not_simulated(params)
    if why is not None:
        print(f"the table's step is not simulated: {why}")
    print(f"wrote {', '.join(str(args.out / n) for n in names)}")
    return 0


def _num(value: float | None, unit: str) -> str:
    return "none" if value is None else f"{value:.3g}{'' if unit == '°' else ' '}{unit}"


def _drive(args: argparse.Namespace) -> tuple[str, str] | None:
    """The compliant table's drive and feedback, checked before anything is written; None: the rigid table."""
    if args.plant == "mujoco":
        if args.drive != "preloaded" or args.feedback != "semi-closed":
            raise UsageError("--drive and --feedback apply with --plant compliant")
        return None
    from xytable.physics.drive import drive

    try:
        return drive(args.drive).name, args.feedback
    except InputError as exc:
        raise UsageError(f"--drive {args.drive}: {exc}") from None
