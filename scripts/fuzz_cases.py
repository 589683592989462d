"""The case families of scripts/fuzz_inputs.py: bad or unusual input for every command, drawn from a seeded RNG.

A :class:`Case` is one command line (or an API snippet) with the files it needs, made in a fresh empty
directory, and what it should end as: ``refuse`` (exit 2, naming one of ``tokens``), ``accept`` (exit 0, and
the ``check`` holds), ``either`` (a refusal by name, or an accepted run that passes its check) or ``fail``
(exit 1 on purpose, a user's own code failing).  Runs that are accepted are kept short (a 1 s steps path on
the analytic plant, small sizes), so that the whole fuzz stays within minutes.
"""

from __future__ import annotations

import json
import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SINAMICS = REPO / "tests" / "data" / "sinamics_style.csv"
WEIGHTS = REPO / "xytable" / "data" / "friction_nn.json"


@dataclass
class Case:
    family: str
    argv: list[str] | None  # the words after ``xytable``; None for an API snippet
    expect: str  # refuse, accept, either, fail
    tokens: tuple[str, ...] = ()  # a refusal names one of these (case-folded)
    files: list[tuple] = field(default_factory=list)  # (kind, name, payload): text, bytes, dir, link, fifo, copy
    api: str | None = None  # a Python snippet, run under python -c
    api_ok: tuple[str, ...] = ()  # exception types besides InputError that are a fair refusal of the snippet
    check: tuple | None = None  # what an accepted run must show: ("dump", dotted, value), ("file", name), ...
    timeout: float = 120.0
    note: str = ""
    leaves: tuple[str, ...] = ()  # entries the case itself makes (an API snippet's first output): not leftovers
    id: str = ""


# -- values --------------------------------------------------------------------------------------------------------

BIG_INT = "1" + "0" * 400  # a 401-digit integer, written out
FLOAT_BAD = [
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "Infinity",
    "1e309",
    "-1e309",
    BIG_INT,
    "-" + BIG_INT,
    "",
    " ",
    "\t",
    "abc",
    "1,5",
    "0x10",
    "1e",
    "1..2",
    "½",
    "1 2",
    "0x1p3",
    "2**3",
    "None",
    "--",
]
FLOAT_EDGE = [
    "1e308",
    "-1e308",
    "1e-310",
    "5e-324",
    "-0",
    "0",
    "-0.0",
    "-1",
    "-7.5",
    "1_000",
    "+2",
    "\u0663",
    " 0.2 ",
    "1e-9",
    "1e9",
    "1e+2",
    ".5",
    "5.",
    "0.1e1",
    "9" * 25,
    "3.0000000000000000001",
]
INT_BAD = [
    "1.5",
    "2.0",
    "1e3",
    "nan",
    "",
    "abc",
    "0x10",
    "-1",
    "0",
    BIG_INT,
    "-" + "9" * 30,
    " ",
    "1,2",
    "True",
    "inf",
    "3.",
    "0b11",
    "10**3",
]
INT_EDGE = ["1_0", " 3 ", "+3", "\u0663", "007", "2"]


def float_value(value: str) -> float | None:
    """What Python's float() reads ``value`` as (argparse's reading), or None."""
    try:
        return float(value)
    except ValueError:
        return None


def bad_float(value: str, positive: bool) -> bool:
    """Whether a float option must refuse ``value``: not a number, not finite, or (positive) not above 0."""
    v = float_value(value)
    return v is None or not math.isfinite(v) or (positive and v <= 0)


def pick(rng: random.Random, pool: list, k: int) -> list:
    return rng.sample(pool, min(k, len(pool)))


def flag(option: str) -> str:
    return option if option.startswith("-") else f"--{option}"


# -- the cheap command lines each family builds on ------------------------------------------------------------------

RUN = ["run", "steps", "--duration", "1", "--plant", "analytic", "--out", "o", "--quiet"]
BASES = {
    "run": RUN,
    "compare": [
        "compare",
        "--compensator",
        "none",
        "--path",
        "steps",
        "--duration",
        "1",
        "--plant",
        "analytic",
        "--repeats",
        "1",
        "--out",
        "o",
        "--quiet",
    ],
    "circular-test": ["circular-test", "--repeats", "1", "--out", "o", "--quiet"],
    "robustness": ["robustness", "--cases", "karnopp", "--repeats", "1", "--out", "o", "--quiet"],
    "reproduce": ["reproduce", "--circle-duration", "5.1", "--steps-duration", "2", "--out", "o", "--quiet"],
    "compare-plants": ["compare-plants", "--duration", "0.5", "--quiet"],
    "loop": ["loop", "--out", "o", "--quiet"],
    "identify": ["identify", "--from-csv", "log.csv", "--out", "o", "--quiet"],
    "identify-exp": ["identify", "--experiment", "stribeck", "--out", "o", "--quiet"],
    "video": [
        "video",
        "steps",
        "--duration",
        "0.3",
        "--fps",
        "5",
        "--size",
        "64x64",
        "--workers",
        "1",
        "--out",
        "v.gif",
        "--quiet",
    ],
    "bench": ["bench", "--quick", "--quiet"],
    "train": [
        "train",
        "--steps",
        "5",
        "--n-profiles",
        "2",
        "--samples",
        "300",
        "--batch",
        "16",
        "--out",
        "w.json",
        "--quiet",
    ],
    "sweep": ["sweep", "s.toml", "--out", "o", "--workers", "1", "--quiet"],
}


def with_options(base: list[str], options: list[str]) -> list[str]:
    """``base`` with ``options`` (pairs and flags) on top: an option of the base that the case gives is dropped."""
    given = {o.split("=")[0] for o in options if o.startswith("--")}
    out, i = [], 0
    while i < len(base):
        word = base[i]
        takes = i + 1 < len(base) and not base[i + 1].startswith("--") and word.startswith("--")
        if word in given and word not in ("--quiet",):
            i += 2 if takes else 1
            continue
        out.append(word)
        i += 1
    return out + options


def on(command: str, options: list[str]) -> list[str]:
    return with_options(BASES[command], options)


def needs(command: str) -> list[tuple]:
    """The fixture files a base command line reads."""
    if command == "identify":
        return [("text", "log.csv", si_log())]
    if command == "sweep":
        return [("text", "s.toml", SWEEP_BASE + '[sweep]\n"path.amplitude_m" = [0.01, 0.02]\n')]
    return []


SWEEP_BASE = '[path]\nname = "steps"\n[plant]\nmodel = "analytic"\n[run]\nduration_s = 1.0\n'


# -- generated data files ------------------------------------------------------------------------------------------


def si_log_rows() -> list[str]:
    """tests/data/sinamics_style.csv in SI (t in s, x in m, force in N): a plateau log identify reads."""
    rows = []
    for line in SINAMICS.read_text().splitlines()[6:]:
        t, counts, torque = (float(v) for v in line.split(","))
        rows.append(f"{t / 1e3:.6g},{counts / 131072 * 0.01:.9g},{torque * 2 * math.pi / 0.01:.6g}")
    return rows


_SI: list[str] = []


def si_log(header: str = "t,x,force", rows: list[str] | None = None) -> str:
    if not _SI:
        _SI.extend(si_log_rows())
    return header + "\n" + "\n".join(_SI if rows is None else rows) + "\n"


def circle_rows(n: int = 2000, radius: float = 0.1) -> list[str]:
    """One ccw then one cw revolution at 1 kHz, with a 2 um four-lobe error: a path circular-test reads."""
    out = []
    for i in range(2 * n):
        phase = 2 * math.pi * (i if i < n else 2 * n - i) / n
        r = radius + 2e-6 * math.sin(4 * phase)
        out.append(f"{i * 0.001:.6f},{r * math.cos(phase):.9f},{r * math.sin(phase):.9f}")
    return out


def circle_csv(header: str = "t_s,x_m,y_m", rows: list[str] | None = None) -> str:
    return header + "\n" + "\n".join(circle_rows() if rows is None else rows) + "\n"


def ballbar_csv(header: str = "angle_deg,radius_mm", turn_back: bool = True) -> str:
    angles = [i * 0.5 for i in range(721)]
    if turn_back:
        angles += angles[::-1][1:]
    rows = [f"{a:g},{100 + 0.002 * math.sin(math.radians(2 * a)):.6f}" for a in angles]
    return header + "\n" + "\n".join(rows) + "\n"


def weights_doc() -> dict:
    return json.loads(WEIGHTS.read_text())


def deep_array(depth: int) -> str:
    return "[" * depth + "1" + "]" * depth


Family = Callable[[random.Random], list[Case]]


# -- the run's own options, read back by --dump-config (nothing runs) -----------------------------------------------

PATH_OF = {
    "radius_m": "circle",
    "frequency_hz": "circle",
    "clockwise": "circle",
    "amplitude_m": "steps",
    "period_s": "steps",
    "side_m": "square",
    "feed_m_s": "square",
}
NEEDS = {  # the options another option applies with
    "plant.drift_tau_s": ["--drift-pct", "5"],
    "plant.drift_t0_s": ["--drift-pct", "5"],
    "plant.ripple_wavelength_m": ["--ripple-pct", "2"],
    "plant.seed": ["--friction-spread-pct", "5"],
    "controller.estimator_bandwidth_hz": ["--velocity-estimator", "observer"],
    "controller.estimator_force_noise_n": ["--velocity-estimator", "kalman"],
    "controller.velocity_filter_s": ["--sensors", "encoder"],
    "controller.encoder_counts_per_rev": ["--sensors", "encoder"],
}


def run_keys(kind: str) -> list:
    from xytable.sim.scenario_keys import KEYS

    return [k for k in KEYS.values() if k.kind == kind and k.option is not None]


def tokens_of(option: str, value: str) -> tuple[str, ...]:
    shown = value.strip()
    return (flag(option), option.lstrip("-"), *([shown[:40]] if shown else []))


def option_words(rng: random.Random, option: str, value: str) -> list[str]:
    """``--opt value`` or ``--opt=value``, drawn; a value that argparse would take for an option goes with =."""
    if value.startswith("-") or rng.random() < 0.4:
        return [f"{flag(option)}={value}"]
    return [flag(option), value]


def dump_case(rng: random.Random, key, value: str, bad: bool, family: str) -> Case:
    path = PATH_OF.get(key.dotted.split(".")[-1], rng.choice(["circle", "steps", "square"]))
    words = option_words(rng, key.option, value)
    argv = ["run", path, *NEEDS.get(key.dotted, []), *words, "--dump-config"]
    check = None
    if not bad and key.kind in ("float", "int") and not (key.dotted == "path.feed_m_s" and path == "circle"):
        check = ("dump", key.dotted, float(value) if key.kind == "float" else int(value))
    return Case(family, argv, "refuse" if bad else "either", tokens_of(key.option, value), check=check)


def fam_run_floats(rng: random.Random) -> list[Case]:
    cases = []
    for key in run_keys("float"):
        for value in pick(rng, FLOAT_BAD, 2) + pick(rng, FLOAT_EDGE, 3):
            cases.append(dump_case(rng, key, value, bad_float(value, key.positive), "run-float"))
    return cases


def int_value(value: str) -> int | None:
    try:
        return int(value)
    except ValueError:
        return None


def fam_run_ints(rng: random.Random) -> list[Case]:
    cases = []
    for key in run_keys("int"):
        for value in pick(rng, INT_BAD, 3) + pick(rng, INT_EDGE, 2):
            cases.append(dump_case(rng, key, value, int_value(value) is None, "run-int"))
    return cases


OTHER_INTS = [
    ("compare", "--repeats", 1),
    ("compare", "--seed", 0),
    ("compare", "--max-runs", 1),
    ("compare", "--workers", 1),
    ("circular-test", "--repeats", 1),
    ("circular-test", "--seed", 0),
    ("circular-test", "--max-runs", 2),
    ("robustness", "--repeats", 1),
    ("robustness", "--max-runs", 1),
    ("robustness", "--workers", 1),
    ("sweep", "--workers", 1),
    ("sweep", "--repeats", 1),
    ("sweep", "--seed", 0),
    ("sweep", "--max-runs", 2),
    ("compare-plants", "--fine-substeps", 1),
    ("video", "--workers", 1),
    ("train", "--seed", 0),
    ("train", "--n-profiles", 1),
    ("train", "--samples", 6),
    ("train", "--steps", 1),
    ("train", "--batch", 1),
    ("train", "--threads", 1),
]


def fam_other_ints(rng: random.Random) -> list[Case]:
    cases = []
    for command, option, least in OTHER_INTS:
        values = pick(rng, INT_BAD, 3) + ([] if command == "compare-plants" else pick(rng, INT_EDGE, 1))
        for value in values:
            n = int_value(value)
            bad = n is None or n < least
            argv = on(command, option_words(rng, option, value))
            cases.append(
                Case(
                    "int-option",
                    argv,
                    "refuse" if bad else "either",
                    tokens_of(option, value),
                    files=needs(command),
                    check=("status0",),
                )
            )
    for value in pick(rng, INT_BAD, 4):  # bench: only what it must refuse (an accepted round runs for minutes)
        argv = ["bench", "--quiet", *option_words(rng, "--rounds", value)]
        cases.append(Case("int-option", argv, "refuse", tokens_of("--rounds", value)))
    return cases


# -- names: compensators, laws, formats and the options with choices -------------------------------------------------

NAME_POOL = [
    "",
    " ",
    ",",
    "none,",
    "nn+",
    "+",
    "none+none",
    "model+model+model",
    "NN",
    "nn ",
    "os:system",
    "xytable:run",
    "nofile.py:X",
    "plug.py:NOPE",
    "plug.py:",
    ":x",
    "plug.py:NOT_A_LAW",
    "broken.py:X",
    "../plug.py:DEMO_COULOMB",
    "none;rm",
    "\u00fcber",
    "n" * 300,
    "plug.py:DEMO_COULOMB",
    "plug.py:DEMO_FRICTION",
    "json:loads",
    "xytable_nope_module:X",
    "karnopp+lugre",
    "mujoco-lugre",
    "frictionless",
    "dob+feedforward",
]
PLUGIN = REPO / "tests" / "plugins" / "xytable_demo_plugin.py"
BROKEN = REPO / "tests" / "plugins" / "xytable_broken_plugin.py"
CHOICE_POOL = [
    "PAPER",
    "paper ",
    "",
    "encoder,ideal",
    "enc",
    "Auto",
    "fast ",
    "mujoco,analytic",
    "EXP",
    "kalman2",
    "nominal,plant",
    "None",
]


def plugin_files() -> list[tuple]:
    return [("copy", "plug.py", PLUGIN), ("copy", "broken.py", BROKEN)]


def fam_names(rng: random.Random) -> list[Case]:
    cases = []
    for option, dotted in (
        ("--compensator", "compensator.name"),
        ("--friction", "plant.friction"),
        ("--friction-y", "plant.friction_y"),
        ("--compensator-y", "compensator.name_y"),
    ):
        for value in pick(rng, NAME_POOL, 8):
            argv = ["run", "steps", *option_words(rng, option, value), "--dump-config"]
            cases.append(
                Case(
                    "names",
                    argv,
                    "either",
                    tokens_of(option, value),
                    files=plugin_files(),
                    check=("dump", dotted, value.strip()),
                )
            )
    for value in ["npz,npz", "NPZ", "csv;npz", "", ",", "npz,", "parquet", "hdf5", "csv,parquet,npz", " csv "]:
        argv = ["run", "steps", *option_words(rng, "--format", value), "--dump-config"]
        cases.append(Case("names", argv, "either", tokens_of("--format", value)))
    for option in ("--sensors", "--engine", "--plant", "--drift-shape", "--model-params", "--velocity-estimator"):
        for value in pick(rng, CHOICE_POOL, 3):
            argv = ["run", "steps", *option_words(rng, option, value), "--dump-config"]
            cases.append(Case("names", argv, "refuse", tokens_of(option, value)))
    return cases


PARAM_POOL = [
    "static_neg_n=nan",
    "=3",
    "static_neg_n",
    "foo=1",
    "static_neg_n=-1",
    "stiffness_n_per_m=1e308",
    "==",
    "a=b=c",
    "static_neg_n=1e-310",
    "static_neg_n=0",
    " static_neg_n = 3 ",
    "static_neg_n=3.2",
    "static_neg_n=3.2,drop_neg_n=1",
    "STATIC_NEG_N=3",
    "static_neg_n=" + BIG_INT,
    "stiffness_n_per_m=3e5",
    "static_neg_n=inf",
    "viscous_pos_n_s_per_m=-5",
    "alpha_m_s=0",
    "static_pos_n=1e300",
]


def fam_friction_params(rng: random.Random) -> list[Case]:
    cases = []
    for value in PARAM_POOL:
        option = rng.choice(["--friction-param", "--friction-param-x", "--friction-param-y"])
        law = rng.choice(["karnopp", "karnopp", "lugre"])
        argv = ["run", "steps", "--friction", law, *option_words(rng, option, value), "--dump-config"]
        name = value.partition("=")[0].strip()
        cases.append(Case("friction-param", argv, "either", (*tokens_of(option, value), *([name] if name else []))))
    return cases


# -- paths: outputs and inputs that are not what they should be ------------------------------------------------------

LONG = "n" * 250
OUT_KINDS = {  # name: (the --out given, its fixtures, expectation)
    "missing-parents": ("a/b/c/o", [], "either"),
    "a-file": ("afile", [("text", "afile", "x\n")], "refuse"),
    "link-to-dir": ("linkdir", [("dir", "real"), ("link", "linkdir", "real")], "either"),
    "symlink-loop": ("loop", [("link", "loop", "loop")], "refuse"),
    "dangling-link": ("dang", [("link", "dang", "nowhere/x")], "either"),
    "name-250": (LONG, [], "either"),
    "name-300": ("n" * 300, [], "refuse"),
    "proc-file": ("/proc/version", [], "refuse"),
    "link-to-dev-null": ("dn", [("link", "dn", "/dev/null")], "refuse"),
    "fifo": ("ff", [("fifo", "ff")], "refuse"),
    "full-dir": ("full", [("dir", "full"), ("text", "full/keep.txt", "mine\n")], "refuse"),
    "dot": (".", [("text", "keep.txt", "mine\n")], "refuse"),
    "empty": ("", [], "refuse"),
    "blank": ("  ", [], "either"),
    "trailing-slash": ("o/", [], "either"),
    "under-a-file": ("afile/o", [("text", "afile", "x\n")], "refuse"),
    "newline": ("a\nb", [], "either"),
}
OUT_COMMANDS = ["run", "compare", "circular-test", "identify", "loop", "robustness", "reproduce", "sweep"]


def fam_out_dirs(rng: random.Random) -> list[Case]:
    cases = []
    for command in OUT_COMMANDS:
        kinds = pick(rng, sorted(OUT_KINDS), 4 if command not in ("loop", "reproduce") else 3)
        for kind in kinds:
            out, files, expect = OUT_KINDS[kind]
            argv = on(command, [f"--out={out}"])
            cases.append(
                Case(
                    "out-dir",
                    argv,
                    expect,
                    ("--out", out.strip()[:40] or "--out"),
                    files=needs(command) + files,
                    check=("status0",),
                    note=kind,
                )
            )
    return cases


FILE_OUT_KINDS = {
    "a-dir": ("d", [("dir", "d")], "refuse"),
    "missing-parent": ("nodir/x", [], "either"),  # a file's parents are made, as an --out directory's are
    "fifo": ("ff", [("fifo", "ff")], "either"),
    "symlink-loop": ("loop", [("link", "loop", "loop")], "refuse"),
    "name-300": ("n" * 300, [], "refuse"),
    "link-to-dir": ("ld", [("dir", "real"), ("link", "ld", "real")], "refuse"),
    "existing": ("have", [("text", "have", "mine\n")], "refuse"),
    "empty": ("", [], "refuse"),
}


def file_out(command: str, option: str, out: str, suffix: str) -> list[str]:
    """The command with its file output at ``out`` (a plain name gets the output's suffix)."""
    plain = out and not out.startswith("n" * 300) and out not in ("d", "ld", "loop", "ff", "have")
    return on(command, [f"{option}={out + suffix if plain else out}"])


def fam_file_outs(rng: random.Random) -> list[Case]:
    cases = []
    targets = [
        ("video", "--out", ".gif"),
        ("train", "--out", ".json"),
        ("bench", "--out", ".json"),
        ("identify-exp", "--export-reference", ".csv"),
        ("train", "--tensorboard", ""),
    ]
    for command, option, suffix in targets:
        kinds = sorted(FILE_OUT_KINDS) if command != "bench" else ["a-dir", "missing-parent", "symlink-loop", "empty"]
        for kind in pick(rng, kinds, 4):
            out, files, expect = FILE_OUT_KINDS[kind]
            if command == "train" and option == "--tensorboard":
                # an empty --tensorboard is none, as the option's default is
                expect = "refuse" if kind in ("existing", "fifo", "symlink-loop", "name-300") else "either"
            argv = file_out(command, option, out, suffix)
            cases.append(
                Case("file-out", argv, expect, (option, out[:40] or option), files=files, check=("status0",), note=kind)
            )
    for ext in ("v.avi", "v", "V.GIF", ".gif", "v.gif.mp4", "v.mp4 "):
        cases.append(
            Case(
                "file-out",
                on("video", [f"--out={ext}"]),
                "either",
                ("--out", ext.strip()),
                check=("status0",),
                note="extension",
            )
        )
    pkg = str(REPO / "xytable" / "data" / "fuzz_should_not_be_here.json")
    cases.append(Case("file-out", on("train", ["--out", pkg]), "refuse", ("--out", "package"), note="into the package"))
    return cases


IN_KINDS = {
    "missing": ("nope.x", []),
    "a-dir": ("d", [("dir", "d")]),
    "dev-null": ("/dev/null", []),
    "dev-zero": ("/dev/zero", []),
    "proc-status": ("/proc/self/status", []),
    "proc-mem": ("/proc/self/mem", []),
    "fifo": ("ff", [("fifo", "ff")]),
    "symlink-loop": ("loop", [("link", "loop", "loop")]),
    "name-300": ("n" * 300, []),
    "binary": ("bin", [("bytes", "bin", bytes(range(256)) * 8)]),
    "empty": ("empty", [("text", "empty", "")]),
    "huge": ("huge", [("text", "huge", "#" + " " * (3 << 20) + "\n")]),
    "link-to-dir": ("ld", [("dir", "real"), ("link", "ld", "real")]),
}
IN_OPTIONS = {  # (argv with {} for the path, extra fixtures)
    "--config": (["run", "--config", "{}", "--dump-config"], []),
    "--weights": (["run", "steps", "--compensator", "nn", "--weights", "{}", "--dump-config"], []),
    "--nominal": (["run", "steps", "--compensator", "feedforward", "--nominal", "{}", "--dump-config"], []),
    "identify --from-csv": (["identify", "--from-csv", "{}", "--out", "o"], []),
    "circular-test --from-csv": (["circular-test", "--from-csv", "{}", "--radius", "0.1", "--out", "o"], []),
    "--log-format": (["identify", "--from-csv", "log.csv", "--log-format", "{}", "--out", "o"], "log"),
    "sweep SPEC": (["sweep", "{}", "--out", "o"], []),
    "train --friction": (["train", "--quick", "--friction", "{}", "--out", "w.json"], []),
    "reproduce --weights": (["reproduce", "--weights", "{}", "--out", "o"], []),
}


def fam_in_paths(rng: random.Random) -> list[Case]:
    cases = []
    for option, (template, extra) in IN_OPTIONS.items():
        for kind in pick(rng, sorted(IN_KINDS), 6):
            path, files = IN_KINDS[kind]
            if option == "train --friction" and not path.startswith("/"):  # it reads a file named *.json
                files = [(f[0], f[1] + ".json", *f[2:]) if f[1] == path else f for f in files]
                path += ".json"
            argv = [w.replace("{}", path) for w in template]
            files = files + ([("text", "log.csv", si_log())] if extra == "log" else [])
            tokens = (path[:40], option.split()[-1])
            cases.append(Case("in-path", argv, "refuse", tokens, files=files, note=kind, timeout=60))
    return cases


# -- scenario files -------------------------------------------------------------------------------------------------

BAD_FOR = {  # a TOML value of the wrong kind, per key kind
    "float": ['"0.1"', "true", "[0.1]", "{a = 1}", "1979-05-27", BIG_INT, "nan", "inf", "-inf", "0x10", "1e400"],
    "int": ["1.5", "true", '"3"', BIG_INT, "-" + BIG_INT, "nan", "[1]", "1e3"],
    "str": ["1", "true", "[]", "{}", "2.5"],
    "bool": ["1", '"true"', "0", "[true]"],
    "list": ['"npz"', "[1]", "[[]]", "true"],
    "params": ['"static_neg_n=3"', "[1]", '{static_neg_n = "3"}', "{static_neg_n = nan}", "{static_neg_n = true}"],
}
TOML_NUMBERS = {"0x10"}  # TOML's own hexadecimal integer (16): a number to a float key, not a wrong kind
EDGE_FOR = {
    "float": ["-0.0", "1e308", "1e-310", "1", "100000000000000000000", "0.2"],
    "int": ["0", "1", "-1", "7"],
    "str": ['""', '" "'],
    "bool": ["true", "false"],
    "list": ['["npz", "npz"]', "[]", '["csv"]'],
    "params": ["{static_neg_n = 3.2}", "{}"],
}


def toml_of(key, value: str) -> str:
    section, name = key.dotted.split(".", 1)
    path = PATH_OF.get(name, "steps") if section == "path" else "steps"
    head = f'[path]\nname = "{path}"\n' + (f"{name} = {value}\n" if section == "path" else "")
    body = f"\n[{section}]\n{name} = {value}\n" if section != "path" else ""
    return head + body


def toml_value(text: str):
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return None


def fam_toml_types(rng: random.Random) -> list[Case]:
    from xytable.sim.scenario_keys import KEYS

    cases = []
    keys = [k for k in KEYS.values() if k.dotted not in ("path.name", "outputs.dir") and k.set is not None]
    for key in pick(rng, keys, 40):
        for value in pick(rng, BAD_FOR[key.kind], 2) + pick(rng, EDGE_FOR[key.kind], 1):
            bad = value in BAD_FOR[key.kind] and value not in TOML_NUMBERS
            parsed = toml_value(value)
            check = None if bad or key.kind not in ("float", "int") else ("dump", key.dotted, parsed)
            argv = ["run", "--config", "s.toml", "--dump-config"]
            files = [("text", "s.toml", toml_of(key, value))]
            tokens = (key.dotted.split(".")[-1], value.strip('"')[:40] or key.dotted)
            cases.append(
                Case(
                    "toml-type", argv, "refuse" if bad else "either", tokens, files=files, check=check, note=key.dotted
                )
            )
    return cases


STEPS = '[path]\nname = "steps"\n'
TOML_SHAPES = {  # name: (text, expectation, tokens)
    "unknown-top-key": (STEPS + "[run]\nduration_s = 1.0\n" + "\nfoo = 1\n", "refuse", ("foo",)),
    "top-level-key": ("foo = 1\n" + STEPS, "refuse", ("foo",)),
    "unknown-table": (STEPS + "[foo]\na = 1\n", "refuse", ("foo",)),
    "misspelled": (STEPS + "amplitud_m = 0.01\n", "refuse", ("amplitud_m",)),
    "wrong-section": (STEPS + "[plant]\nkp_per_s = 5.0\n", "refuse", ("kp_per_s",)),
    "sweep-in-run": (STEPS + '[sweep]\n"path.amplitude_m" = [0.01, 0.02]\n', "refuse", ("sweep",)),
    "nested-table": (STEPS + "[path.sub]\na = 1\n", "refuse", ("sub", "path")),
    "array-of-tables": ('[[path]]\nname = "steps"\n', "refuse", ("path",)),
    "deep-array-top": (STEPS + "a = " + deep_array(5000) + "\n", "refuse", ("a", "deep", "nest")),
    "deep-array-key": (STEPS + "amplitude_m = " + deep_array(5000) + "\n", "refuse", ("amplitude_m", "nest")),
    "deep-inline": (
        STEPS + "[run]\nduration_s = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n",
        "refuse",
        ("duration_s", "nest"),
    ),
    "duplicate-key": (STEPS + "amplitude_m = 0.01\namplitude_m = 0.02\n", "refuse", ("amplitude_m",)),
    "duplicate-table": (STEPS + "[run]\nduration_s = 1.0\n[run]\nseed = 1\n", "refuse", ("run",)),
    "empty-file": ("", "refuse", ("empty", "s.toml")),
    "only-comments": ("# nothing\n", "refuse", ("empty", "s.toml")),
    "only-schema": ("schema_version = 1\n", "refuse", ("s.toml", "path")),
    "empty-tables": ("[path]\n[run]\n[plant]\n", "refuse", ("s.toml", "path")),
    "empty-path-table": ("[path]\n", "refuse", ("path",)),
    "schema-2": ("schema_version = 2\n" + STEPS, "refuse", ("schema_version",)),
    "schema-str": ('schema_version = "1"\n' + STEPS, "refuse", ("schema_version",)),
    "schema-float": ("schema_version = 1.0\n" + STEPS, "refuse", ("schema_version",)),
    "schema-bool": ("schema_version = true\n" + STEPS, "refuse", ("schema_version",)),
    "schema-big": (f"schema_version = {BIG_INT}\n" + STEPS, "refuse", ("schema_version",)),
    "name-case": ('[path]\nname = "Steps"\n', "refuse", ("Steps",)),
    "name-space": ('[path]\nname = "steps "\n', "refuse", ("steps",)),
    "name-empty": ('[path]\nname = ""\n', "refuse", ("name",)),
    "digest-wrong": (STEPS + '[compensator]\nname = "nn"\nweights_digest = "abc"\n', "refuse", ("weights_digest",)),
    "nominal-digest": (STEPS + '[compensator]\nnominal_digest = "abc"\n', "refuse", ("nominal_digest",)),
    "format-string": (STEPS + '[outputs]\nformat = "npz"\n', "refuse", ("format",)),
    "outputs-dir-int": (STEPS + "[outputs]\ndir = 5\n", "refuse", ("dir",)),
    "controller-x-vff": (STEPS + "[controller_x]\nvelocity_ff = 0.5\n", "either", ("velocity_ff",)),
    "grid-offset": (STEPS + "[controller_x]\ngrid_offset = 2.5\n", "either", ("grid_offset",)),
    "crlf": (STEPS.replace("\n", "\r\n") + "amplitude_m = 0.02\r\n", "accept", ()),
    "bom": ("\ufeff" + STEPS, "accept", ()),
    "long-string": (STEPS + '[compensator]\nname = "' + "x" * 500_000 + '"\n', "refuse", ("name", "x" * 20)),
    "unicode-key": (STEPS + "ampl\u00eftude_m = 0.01\n", "refuse", ("ampl",)),
    "quoted-dotted": ('"path.name" = "steps"\n', "refuse", ("path.name",)),
    "dotted-keys": ('path.name = "steps"\npath.amplitude_m = 0.03\n', "accept", ()),
    "friction-params-str": (STEPS + '[plant]\nfriction_params = "static_neg_n=3"\n', "refuse", ("friction_params",)),
    "friction-params-nan": (STEPS + "[plant]\nfriction_params = {static_neg_n = nan}\n", "refuse", ("static_neg_n",)),
    "friction-params-deep": (STEPS + "[plant]\nfriction_params = {a = {b = 1}}\n", "refuse", ("friction_params", "a")),
    "friction-params-unknown": (STEPS + "[plant]\nfriction_params = {nope = 1.0}\n", "refuse", ("nope",)),
    "both-frequency-feed": (
        '[path]\nname = "circle"\nfrequency_hz = 0.5\nfeed_m_s = 0.5\n',
        "refuse",
        ("feed_m_s", "frequency"),
    ),
    "datetime-seed": (STEPS + "[run]\nseed = 1979-05-27T07:32:00Z\n", "refuse", ("seed",)),
}


def fam_toml_shapes(rng: random.Random) -> list[Case]:
    cases = []
    for name, (text, expect, tokens) in TOML_SHAPES.items():
        argv = ["run", "--config", "s.toml", "--dump-config"]
        cases.append(Case("toml-shape", argv, expect, (*tokens, "s.toml"), files=[("text", "s.toml", text)], note=name))
    raw = {"invalid-utf8": STEPS.encode() + b"# \xff\xfe\n", "nul-byte": STEPS.encode() + b"a = \x00\n"}
    for name, data in raw.items():
        argv = ["run", "--config", "s.toml", "--dump-config"]
        cases.append(Case("toml-shape", argv, "refuse", ("s.toml",), files=[("bytes", "s.toml", data)], note=name))
    over = STEPS + "[run]\nduration_s = 1.0\n"  # the options over a file
    for words, expect, check in (
        (["--duration", "2"], "accept", ("dump", "run.duration_s", 2.0)),
        (["circle"], "either", ("dump", "path.name", "circle")),
        (["--amplitude", "0.03"], "accept", ("dump", "path.amplitude_m", 0.03)),
        (["circle", "--amplitude", "0.03"], "refuse", None),
    ):
        argv = ["run", "--config", "s.toml", *words, "--dump-config"]
        cases.append(
            Case(
                "toml-shape",
                argv,
                expect,
                ("--amplitude", "circle", "amplitude"),
                files=[("text", "s.toml", over)],
                check=check,
                note="options over a file",
            )
        )
    return cases


# -- weights files: the shipped network, edited ------------------------------------------------------------------


def _set(doc: dict, dotted: str, value) -> dict:
    *parents, last = dotted.split(".")
    node = doc
    for p in parents:
        node = node[p]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return doc


DELETE = object()
NAN = float("nan")
WEIGHT_EDITS = [  # (key, new value, expectation)
    *(
        (k, DELETE, "refuse")
        for k in (
            "format",
            "version",
            "architecture",
            "input_scale_m_s",
            "output_scale_n",
            "W1",
            "b1",
            "W2",
            "b2",
            "architecture.layers",
        )
    ),
    ("format", "xytable-friction-nn2", "refuse"),
    ("version", 2, "refuse"),
    ("version", True, "refuse"),
    ("version", "1", "refuse"),
    ("version", 1.0, "either"),
    ("input_scale_m_s", 0, "refuse"),
    ("input_scale_m_s", -1, "refuse"),
    ("input_scale_m_s", NAN, "refuse"),
    ("input_scale_m_s", float("inf"), "refuse"),
    ("input_scale_m_s", 1e300, "either"),
    ("input_scale_m_s", "0.1", "refuse"),
    ("input_scale_m_s", True, "refuse"),
    ("output_scale_n", 10**400, "refuse"),
    ("output_scale_n", 1e-310, "either"),
    ("architecture.layers", [5, 6, 1], "refuse"),
    ("architecture.layers", [5, 5, 2], "refuse"),
    ("architecture.layers", [6, 5, 1], "refuse"),
    ("architecture.layers", [5, 0, 1], "refuse"),
    ("architecture.layers", [5, 5, 1, 1], "refuse"),
    ("architecture.layers", [5.0, 5, 1], "refuse"),
    ("architecture.layers", ["5", 5, 1], "refuse"),
    ("architecture.layers", [], "refuse"),
    ("architecture.hidden_activation", "relu", "refuse"),
    ("architecture.output_activation", "sigmoid", "refuse"),
    ("architecture", [5, 5, 1], "refuse"),
    ("W1", [], "refuse"),
    ("b2", [NAN], "refuse"),
    ("b2", [1e5], "refuse"),
    ("b2", ["x"], "refuse"),
    ("b2", [True], "refuse"),
    ("b2", [[0.0]], "refuse"),
    ("b2", 0.0, "refuse"),
    ("b2", [10**400], "refuse"),
    ("W3", [[0.0]], "refuse"),
    ("b3", [0.0], "refuse"),
    ("foo", 1, "either"),
    ("friction.static_pos_n", -5.0, "either"),
    ("config.input_scale_m_s", 7.0, "either"),
]


def edited_weights(key: str, value) -> str:
    return json.dumps(_set(weights_doc(), key, value), allow_nan=True)


WEIGHTS_ARGV = ["run", "steps", "--compensator", "nn", "--weights", "w.json", "--dump-config"]


def fam_weights(rng: random.Random) -> list[Case]:
    cases = []
    for key, value, expect in WEIGHT_EDITS:
        text = edited_weights(key, value)
        shown = "deleted" if value is DELETE else repr(value)[:30]
        cases.append(
            Case(
                "weights",
                WEIGHTS_ARGV,
                expect,
                (key.split(".")[-1], "w.json"),
                files=[("text", "w.json", text)],
                note=f"{key} = {shown}",
            )
        )
    good = WEIGHTS.read_text()
    whole = {
        "duplicate-W1": good.replace('"W1":', '"W1": [[0.0]], "W1":', 1),
        "duplicate-format": good.replace('"format":', '"format": "other", "format":', 1),
        "deep": "[" * 100_000 + "]" * 100_000,
        "not-object": "[]",
        "null": "null",
        "truncated": good[: len(good) // 2],
        "bom": "\ufeff" + good,
        "empty": "",
        "huge": good[:-2] + ', "pad": "' + "x" * (20 << 20) + '"}\n',
    }
    for name, text in whole.items():
        expect = "refuse"
        cases.append(Case("weights", WEIGHTS_ARGV, expect, ("w.json",), files=[("text", "w.json", text)], note=name))
    for key, value in (("input_scale_m_s", 1e300), ("output_scale_n", 1e-310), ("version", 1.0)):
        argv = [*RUN, "--compensator", "nn", "--weights", "w.json"]
        cases.append(
            Case(
                "weights",
                argv,
                "either",
                (key,),
                files=[("text", "w.json", edited_weights(key, value))],
                check=("metrics",),
                note=f"a run with {key} = {value!r}",
            )
        )
    return cases


# -- logs for identify --------------------------------------------------------------------------------------------


def log_variants(rng: random.Random) -> dict[str, tuple[str, str, tuple[str, ...]]]:
    """name: (the log's text, expectation, tokens)."""
    rows = si_log_rows()
    i = rng.randrange(100, len(rows) - 100)
    swapped = [*rows[:i], rows[i + 1], rows[i], *rows[i + 2 :]]
    t0, x0, f0 = rows[i].split(",")
    return {
        "t-in-ms-header": (si_log("t [ms],x,force"), "refuse", ("ms", "t")),
        "t-units-s": (si_log("t [s],x [m],force [N]"), "accept", ()),
        "t-minutes": (si_log("t [min],x,force"), "refuse", ("min",)),
        "x-furlong": (si_log("t,x [furlong],force"), "refuse", ("furlong",)),
        "t_ms-name": (si_log("t_ms,x,force"), "refuse", ("t_ms", "ms")),
        "x_mm-name": (si_log("t,x_mm,force"), "refuse", ("x_mm", "mm")),
        "time-name": (si_log("Time,x,force"), "either", ("Time",)),
        "upper-names": (si_log("T,X,FORCE"), "either", ("T",)),
        "duplicate-column": (si_log("t,x,x"), "refuse", ("x",)),
        "missing-force": (si_log("t,x", [",".join(r.split(",")[:2]) for r in rows]), "refuse", ("force",)),
        "huge-header": (si_log("t,x,force," + "h" * 200_000), "either", ("h" * 10, "header")),
        "many-columns": (si_log("t,x,force," + ",".join(f"c{k}" for k in range(20000))), "either", ("c1", "col")),
        "nan-row": (si_log(rows=[*rows[:i], f"{t0},nan,{f0}", *rows[i + 1 :]]), "refuse", ("nan", f"line {i + 2}")),
        "inf-force": (si_log(rows=[*rows[:i], f"{t0},{x0},inf", *rows[i + 1 :]]), "refuse", ("inf", f"{i + 2}")),
        "empty-cell": (si_log(rows=[*rows[:i], f"{t0},,{f0}", *rows[i + 1 :]]), "refuse", (f"{i + 2}",)),
        "text-cell": (si_log(rows=[*rows[:i], f"{t0},abc,{f0}", *rows[i + 1 :]]), "refuse", ("abc", f"{i + 2}")),
        "extra-field": (si_log(rows=[*rows[:i], rows[i] + ",9", *rows[i + 1 :]]), "refuse", (f"{i + 2}",)),
        "short-row": (si_log(rows=[*rows[:i], f"{t0},{x0}", *rows[i + 1 :]]), "refuse", (f"{i + 2}",)),
        "one-row": (si_log(rows=rows[:1]), "refuse", ("log.csv",)),
        "two-rows": (si_log(rows=rows[:2]), "refuse", ("log.csv",)),
        "header-only": (si_log(rows=[]).rstrip("\n") + "\n", "refuse", ("log.csv",)),
        "unsorted-time": (si_log(rows=swapped), "refuse", ("time", f"{i + 2}", f"{i + 3}")),
        "reversed-time": (si_log(rows=rows[::-1]), "refuse", ("time", "t")),
        # a sample logged twice is read as two rows: the plateau fit takes them as they are
        "duplicate-time": (si_log(rows=[*rows[:i], rows[i], rows[i], *rows[i + 1 :]]), "either", ("time", "t")),
        "constant-time": (si_log(rows=[f"0,{r.split(',', 1)[1]}" for r in rows]), "refuse", ("time", "t")),
        "time-gap": (
            si_log(rows=rows[:i] + [f"{float(r.split(',')[0]) + 5},{r.split(',', 1)[1]}" for r in rows[i:]]),
            "either",
            ("gap",),
        ),
        "huge-values": (si_log(rows=[f"{r.split(',')[0]},1e308,1e308" for r in rows]), "refuse", ("x", "force")),
        "all-still": (si_log(rows=[f"{r.split(',')[0]},0,0" for r in rows]), "refuse", ("log.csv", "plateau")),
        "empty-file": ("", "refuse", ("log.csv", "empty")),
        "binary": ("\x00\x01\x02garbage\x7f" * 50, "refuse", ("log.csv",)),
        "semicolons-decimal-comma": (
            si_log("t;x;force", [r.replace(",", ";").replace(".", ",") for r in rows]),
            "accept",
            (),
        ),
        "tabs": (si_log("t\tx\tforce", [r.replace(",", "\t") for r in rows]), "either", ("tab",)),
        "crlf": (si_log().replace("\n", "\r\n"), "accept", ()),
        "bom": ("\ufeff" + si_log(), "accept", ()),
        "negative-start": (
            si_log(rows=[f"{float(r.split(',')[0]) - 1},{r.split(',', 1)[1]}" for r in rows]),
            "accept",
            (),
        ),
    }


def fam_identify_logs(rng: random.Random) -> list[Case]:
    cases = []
    for name, (text, expect, tokens) in log_variants(rng).items():
        argv = ["identify", "--from-csv", "log.csv", "--out", "o", "--quiet"]
        cases.append(
            Case(
                "identify-log",
                argv,
                expect,
                (*tokens, "log.csv"),
                files=[("text", "log.csv", text)],
                check=("file", "o/identified.json"),
                note=name,
            )
        )
    return cases


IDENTIFY_OPTIONS = [  # (options, expectation, tokens)
    (["--units", "t=ms"], "either", ("ms", "units")),
    (["--units", "x=mm"], "either", ("mm", "units")),
    (["--units", "t=furlong"], "refuse", ("furlong",)),
    (["--units", "bogus=s"], "refuse", ("bogus",)),
    (["--units", "t="], "refuse", ("t=",)),
    (["--units", ""], "refuse", ("units",)),
    (["--columns", "t=Nope"], "refuse", ("Nope",)),
    (["--columns", "t=x"], "refuse", ("t=x", "x")),
    (["--columns", "nope=t"], "refuse", ("nope",)),
    (["--columns", "t=t,t=x"], "refuse", ("t",)),
    (["--kt", "2"], "refuse", ("kt",)),
    (["--kt", "0"], "refuse", ("kt",)),
    (["--counts-per-m", "1000"], "refuse", ("counts-per-m",)),
    (["--lead-m", "nan"], "refuse", ("lead-m",)),
    (["--rated-torque-n-m", "1"], "refuse", ("rated-torque",)),
    (["--mass-kg", "1,2,3"], "refuse", ("mass-kg",)),
    (["--mass-kg", "0"], "refuse", ("mass-kg",)),
    (["--mass-kg", "15,"], "refuse", ("mass-kg",)),
    (["--mass-kg", "1e308"], "either", ("mass-kg", "1e+308", "1e308")),
    (["--mass-kg", "1e-310"], "either", ("mass-kg",)),
    (["--mass-kg", "15"], "accept", ()),
    (["--fit", "loop"], "refuse", ("loop", "ref")),
    (["--law", "lugre"], "refuse", ("lugre",)),
    (["--law", "lugre", "--fit", "loop"], "refuse", ("lugre", "loop", "ref")),
    (["--export-reference", "ref.csv"], "refuse", ("export-reference",)),
    (["--kp", "5"], "refuse", ("kp",)),
    (["--friction", "lugre"], "refuse", ("friction",)),
    (["--sensors", "encoder"], "refuse", ("sensors",)),
]
LOG_FORMATS = {
    "unknown-key": ("[log]\nnope = 1\n", "refuse", ("nope",)),
    "columns-not-table": ('[log]\ncolumns = "t=Time"\n', "refuse", ("columns",)),
    "units-bad": ('[log]\nunits = {t = "furlong"}\n', "refuse", ("furlong",)),
    "kt-string": ('[log]\nkt = "2"\n', "refuse", ("kt",)),
    "empty-log": ("[log]\n", "either", ("log",)),
    "no-log": ("[other]\na = 1\n", "refuse", ("log",)),
    "deep": ("[log]\nunits = " + deep_array(5000) + "\n", "refuse", ("units", "nest")),
    "lead-nan": ("[log]\nlead_m = nan\n", "refuse", ("lead_m",)),
    "valid": ('[log]\nunits = {t = "s", x = "m", force = "N"}\n', "accept", ()),
    "duplicate": ("[log]\nkt = 1.0\nkt = 2.0\n", "refuse", ("kt",)),
}


def fam_identify_options(rng: random.Random) -> list[Case]:
    cases = []
    files = [("text", "log.csv", si_log())]
    for options, expect, tokens in IDENTIFY_OPTIONS:
        argv = on("identify", options)
        cases.append(Case("identify-option", argv, expect, tokens, files=files, check=("file", "o/identified.json")))
    for name, (text, expect, tokens) in LOG_FORMATS.items():
        argv = on("identify", ["--log-format", "f.toml"])
        cases.append(
            Case(
                "identify-option",
                argv,
                expect,
                (*tokens, "f.toml"),
                note=name,
                files=[*files, ("text", "f.toml", text)],
                check=("file", "o/identified.json"),
            )
        )
    for logs, expect in (
        (["log.csv", "log.csv"], "either"),
        (["log.csv", "bad.csv"], "refuse"),
        (["log.csv", "nope.csv"], "refuse"),
    ):
        argv = ["identify", "--from-csv", *logs, "--out", "o", "--quiet"]
        bad = ("text", "bad.csv", "t,x,force\n0,0,nan\n")
        cases.append(
            Case(
                "identify-option",
                argv,
                expect,
                ("bad.csv", "nope.csv"),
                files=[*files, bad],
                check=("file", "o/identified.json"),
                note="several logs",
            )
        )
    return cases


# -- measured paths for circular-test -----------------------------------------------------------------------------


def path_variants(rng: random.Random) -> dict[str, tuple[str, str, tuple[str, ...]]]:
    rows = circle_rows()
    i = rng.randrange(50, len(rows) - 50)
    t0, _x0, y0 = rows[i].split(",")
    return {
        "ms-mm-header": (circle_csv("t [ms],x [mm],y [mm]"), "refuse", ("mm", "ms", "unit")),
        "t-x-y": (circle_csv("t,x,y"), "accept", ()),
        "time-name": (circle_csv("time,x,y"), "either", ("time",)),
        "missing-y": (circle_csv("t_s,x_m", [r.rsplit(",", 1)[0] for r in rows]), "refuse", ("y_m", "y")),
        "extra-z": (circle_csv("t_s,x_m,y_m,z_m", [r + ",0" for r in rows]), "either", ("z_m",)),
        "nan-row": (circle_csv(rows=[*rows[:i], f"{t0},nan,{y0}", *rows[i + 1 :]]), "refuse", ("nan", f"{i + 2}")),
        "one-row": (circle_csv(rows=rows[:1]), "refuse", ("p.csv",)),
        "three-rows": (circle_csv(rows=rows[:3]), "refuse", ("p.csv",)),
        "unsorted": (circle_csv(rows=[*rows[:i], rows[i + 1], rows[i], *rows[i + 2 :]]), "refuse", ("time", "t_s")),
        "duplicate-time": (circle_csv(rows=[*rows[:i], rows[i], *rows[i:]]), "refuse", ("time", "t_s")),
        "all-zero": (circle_csv(rows=[f"{r.split(',')[0]},0,0" for r in rows]), "refuse", ("p.csv", "radius")),
        "one-direction": (circle_csv(rows=rows[: len(rows) // 2]), "either", ("direction", "ccw", "cw")),
        "huge-header": (circle_csv("t_s,x_m,y_m," + "h" * 100_000), "either", ("h" * 10,)),
        "huge-values": (circle_csv(rows=[f"{r.split(',')[0]},1e308,1e308" for r in rows]), "refuse", ("x_m", "p.csv")),
        "empty": ("", "refuse", ("p.csv", "empty")),
        "straight-line": (
            circle_csv(rows=[f"{k * 0.001},{k * 1e-5},0" for k in range(4000)]),
            "refuse",
            ("p.csv", "circle", "radius"),
        ),
    }


def with_line(text: str, k: int, line: str) -> str:
    lines = text.splitlines()
    lines[k] = line
    return "\n".join(lines) + "\n"


BALLBAR = {
    "radius-mm": (ballbar_csv(), [], "accept"),
    "deviation-um": (ballbar_csv("angle_deg,deviation_um").replace(",100.", ",0."), [], "either"),
    "with-feed": (ballbar_csv(), ["--feed", "0.3"], "accept"),
    "direction-cw": (ballbar_csv(), ["--direction", "cw"], "either"),
    "one-pass": (ballbar_csv(turn_back=False), [], "accept"),
    "radius-m-header": (ballbar_csv("angle_deg,radius_m"), [], "refuse"),
    "nan-radius": (with_line(ballbar_csv(), 11, "5,nan"), [], "refuse"),
    "negative-radius": (ballbar_csv().replace(",100.", ",-100."), [], "refuse"),
    "two-turns-one-way": (
        "angle_deg,radius_mm\n" + "\n".join(f"{a * 0.5},100" for a in range(1441)) + "\n",
        [],
        "either",
    ),
    "feed-zero": (ballbar_csv(), ["--feed", "0"], "refuse"),
}
CIRCULAR_OPTIONS = [
    (["--centre", "1"], "refuse", ("centre",)),
    (["--centre", "1,2,3"], "refuse", ("centre",)),
    (["--centre", "nan,0"], "refuse", ("centre", "nan")),
    (["--centre", ""], "refuse", ("centre",)),
    (["--centre", " , "], "refuse", ("centre",)),
    (["--centre=1e308,0"], "either", ("centre",)),
    (["--centre", "0,0"], "accept", ()),
    (["--direction", "cw"], "refuse", ("direction",)),
    (["--feed", "0.3"], "refuse", ("feed",)),
    (["--radius", "0.05"], "either", ("radius",)),
    (["--radius", "1e308"], "either", ("radius",)),
    (["--radius", "1e-310"], "either", ("radius",)),
    (["--repeats", "3"], "refuse", ("repeats",)),
    (["--compensator", "nn"], "refuse", ("compensator",)),
    (["--kp", "5"], "refuse", ("kp",)),
    (["--weights", "w.json"], "refuse", ("weights",)),
    (["--machine-temp", "-300"], "either", ("machine-temp", "-300")),
    (["--machine-temp", "nan"], "refuse", ("machine-temp",)),
    (["--air-temp", "1e308"], "either", ("air-temp",)),
    (["--expansion=-1e308"], "either", ("expansion",)),
    (["--expansion", "11.5"], "either", ("expansion",)),  # recorded on the sheet with the standard 20 C
    (["--expansion", "11.5", "--machine-temp", "25"], "accept", ()),
    (["--machine", "<script>alert(1)</script>"], "accept", ()),
    (["--operator", "a\nb|c"], "accept", ()),
    (["--machine", "m" * 20000], "either", ("machine",)),
    (["--machine", ""], "either", ("machine",)),
]


def fam_circular(rng: random.Random) -> list[Case]:
    cases = []
    base = ["circular-test", "--from-csv", "p.csv", "--radius", "0.1", "--out", "o", "--quiet"]
    for name, (text, expect, tokens) in path_variants(rng).items():
        cases.append(
            Case(
                "circular-csv",
                base,
                expect,
                (*tokens, "p.csv"),
                files=[("text", "p.csv", text)],
                check=("file", "o/report.json"),
                note=name,
            )
        )
    for name, (text, options, expect) in BALLBAR.items():
        argv = with_options(base, options)
        cases.append(
            Case(
                "circular-csv",
                argv,
                expect,
                ("p.csv", "radius", "angle", "feed"),
                files=[("text", "p.csv", text)],
                check=("file", "o/report.json"),
                note=name,
            )
        )
    files = [("text", "p.csv", circle_csv()), ("copy", "w.json", WEIGHTS)]
    for options, expect, tokens in CIRCULAR_OPTIONS:
        check = ("html-safe", "o/report.html") if "<script>" in " ".join(options) else ("file", "o/report.json")
        cases.append(Case("circular-option", with_options(base, options), expect, tokens, files=files, check=check))
    for options in (["--centre", "0,0"], ["--direction", "cw"], ["--machine-temp", "20"], ["--expansion", "1"]):
        cases.append(
            Case(
                "circular-option",
                on("circular-test", options),
                "refuse",
                (options[0],),
                note="a measured path's option on the simulated test",
            )
        )
    return cases


# -- sweeps ---------------------------------------------------------------------------------------------------------

SWEEP_TABLES = {  # the [sweep] part of the spec: (text, expectation, tokens)
    "empty-table": ("[sweep]\n", "refuse", ("sweep", "nothing")),
    "not-a-list": ('[sweep]\n"path.amplitude_m" = 0.01\n', "refuse", ("amplitude_m",)),
    "empty-list": ('[sweep]\n"path.amplitude_m" = []\n', "refuse", ("amplitude_m",)),
    "nested-list": ('[sweep]\n"path.amplitude_m" = [[0.01]]\n', "refuse", ("amplitude_m",)),
    "strings": ('[sweep]\n"path.amplitude_m" = ["a", "b"]\n', "refuse", ("amplitude_m",)),
    "bools": ('[sweep]\n"path.amplitude_m" = [true]\n', "refuse", ("amplitude_m",)),
    "nan": ('[sweep]\n"path.amplitude_m" = [nan, 0.01]\n', "refuse", ("amplitude_m", "nan")),
    "mixed": ('[sweep]\n"path.amplitude_m" = [0.01, "x"]\n', "refuse", ("amplitude_m",)),
    "huge": ('[sweep]\n"path.amplitude_m" = [1e308, 0.01]\n', "either", ("amplitude_m",)),
    "unknown-key": ('[sweep]\n"path.amplitud_m" = [0.01]\n', "refuse", ("amplitud_m",)),
    "nested-tables": ("[sweep.path]\namplitude_m = [0.01, 0.02]\n", "accept", ()),
    "random-n0": ('[sweep.random]\nn = 0\n"path.amplitude_m" = [0.01, 0.02]\n', "refuse", ("n",)),
    "random-n-float": ('[sweep.random]\nn = 1.5\n"path.amplitude_m" = [0.01, 0.02]\n', "refuse", ("n",)),
    "random-n-bool": ('[sweep.random]\nn = true\n"path.amplitude_m" = [0.01, 0.02]\n', "refuse", ("n",)),
    "random-n-huge": ('[sweep.random]\nn = 1000000\n"path.amplitude_m" = [0.01, 0.02]\n', "refuse", ("runs", "n")),
    "random-n-400": (f'[sweep.random]\nn = {BIG_INT}\n"path.amplitude_m" = [0.01, 0.02]\n', "refuse", ("n",)),
    "random-seed-neg": ('[sweep.random]\nn = 2\nseed = -1\n"path.amplitude_m" = [0.01, 0.02]\n', "refuse", ("seed",)),
    "random-seed-float": (
        '[sweep.random]\nn = 2\nseed = 1.5\n"path.amplitude_m" = [0.01, 0.02]\n',
        "refuse",
        ("seed",),
    ),
    "random-reversed": ('[sweep.random]\nn = 2\n"path.amplitude_m" = [0.02, 0.01]\n', "either", ("amplitude_m",)),
    "random-no-keys": (
        '[sweep]\n"path.amplitude_m" = [0.01, 0.02]\n[sweep.random]\nn = 4\n',
        "refuse",
        ("random", "n"),
    ),
    "random-unknown": ('[sweep.random]\nn = 2\n"path.nope" = [0.01, 0.02]\n', "refuse", ("nope",)),
    "random-unknown-word": ('[sweep.random]\nn = 2\nsed = 3\n"path.amplitude_m" = [0.01, 0.02]\n', "refuse", ("sed",)),
    "sweep-scalar": ("sweep = 5\n", "refuse", ("sweep",)),
    "sweep-array-tables": ('[[sweep]]\n"path.amplitude_m" = [0.01]\n', "refuse", ("sweep",)),
    "deep": ('[sweep]\n"path.amplitude_m" = ' + deep_array(5000) + "\n", "refuse", ("amplitude_m", "nest")),
    "bad-path-name": ('[sweep]\n"path.name" = ["steps", "bogus"]\n', "refuse", ("bogus",)),
    "sweep-outputs-dir": ('[sweep]\n"outputs.dir" = ["a", "b"]\n', "refuse", ("outputs.dir",)),
    "sweep-engine": ('[sweep]\n"run.engine" = ["python", "fast"]\n', "accept", ()),
    "one-point-refused": ('[sweep]\n"path.amplitude_m" = [0.01, 50.0]\n', "accept", ()),
    "all-refused": ('[sweep]\n"path.amplitude_m" = [50.0, 60.0]\n', "refuse", ("refused", "amplitude")),
    "repeats-0": ('[sweep]\n"run.repeats" = [0, 1]\n', "refuse", ("repeats",)),
}
SWEEP_FLAGS = [
    (["--sweep", "path.amplitude_m"], "refuse", ("path.amplitude_m",)),
    (["--sweep", "=1,2"], "refuse", ("=1,2",)),
    (["--sweep", "path.amplitude_m="], "refuse", ("path.amplitude_m",)),
    (["--sweep", "path.amplitude_m=0.01,,0.02"], "refuse", ("empty", "0.01,,0.02")),
    (["--sweep", "path.amplitude_m=0.01,x"], "refuse", ("'x'", "amplitude")),
    (["--sweep", "nope.key=1"], "refuse", ("nope.key",)),
    (["--sweep", "run.repeats=1.5"], "refuse", ("1.5",)),
    (["--sweep", "controller.estimator_disturbance=yes"], "refuse", ("yes",)),
    (["--sweep", "path.amplitude_m=nan"], "refuse", ("nan", "amplitude")),
    (["--sweep", "compensator.name=none,bogus"], "refuse", ("bogus",)),
    (["--sweep", "outputs.format=npz"], "refuse", ("format",)),
    (["--sweep", "outputs.dir=x"], "refuse", ("dir",)),
    (["--sweep", "path.amplitude_m=0.01,0.01"], "either", ("amplitude",)),
    (["--sweep", "path.amplitude_m=1_0e-3,0.02"], "either", ("amplitude",)),
    (["--address", "127.0.0.1:1"], "refuse", ("address",)),
    (["--max-runs", "1"], "refuse", ("max-runs", "runs")),
    (["--backend", "dask"], "refuse", ("backend",)),
    (["--repeats", "0"], "refuse", ("repeats",)),
    (["--seed", "-1"], "refuse", ("seed",)),
    (["--workers", "0"], "refuse", ("workers",)),
]


def fam_sweep(rng: random.Random) -> list[Case]:
    cases = []
    for name, (table, expect, tokens) in SWEEP_TABLES.items():
        files = [("text", "s.toml", SWEEP_BASE + table)]
        cases.append(
            Case(
                "sweep",
                BASES["sweep"],
                expect,
                (*tokens, "s.toml"),
                files=files,
                check=("rows", "o/results.csv"),
                note=name,
            )
        )
    for options, expect, tokens in SWEEP_FLAGS:
        cases.append(
            Case("sweep", on("sweep", options), expect, tokens, files=needs("sweep"), check=("rows", "o/results.csv"))
        )
    plain = [("text", "s.toml", SWEEP_BASE)]
    cases.append(Case("sweep", BASES["sweep"], "refuse", ("nothing", "s.toml"), files=plain, note="no axes"))
    cases.append(
        Case(
            "sweep",
            on("sweep", ["--sweep", "path.amplitude_m=0.01,0.02"]),
            "accept",
            files=plain,
            check=("rows", "o/results.csv"),
            note="axes only from --sweep",
        )
    )
    return cases


# -- options that do not apply together ---------------------------------------------------------------------------

W = [("copy", "w.json", WEIGHTS)]
COMBOS = [  # (argv, tokens, fixtures); each must be refused
    (["run", "steps", "--stream", "--format", "csv", "--out", "o"], ("--format", "stream"), []),
    (["run", "steps", "--stream", "--repeats", "2", "--out", "o"], ("--repeats", "stream"), []),
    (["run", "steps", "--weights", "w.json", "--dump-config"], ("--weights",), W),
    (["run", "steps", "--nominal", "w.json", "--dump-config"], ("--nominal",), W),
    (["run", "steps", "--radius", "0.1", "--dump-config"], ("--radius",), []),
    (["run", "circle", "--amplitude", "0.01", "--dump-config"], ("--amplitude",), []),
    (["run", "steps", "--feed", "0.1", "--dump-config"], ("--feed",), []),
    (["run", "circle", "--side", "0.1", "--dump-config"], ("--side",), []),
    (["run", "steps", "--clockwise", "--dump-config"], ("--clockwise",), []),
    (["run", "circle", "--period", "2", "--dump-config"], ("--period",), []),
    (["run", "steps", "--estimator-bandwidth-hz", "30", "--dump-config"], ("--estimator-bandwidth-hz",), []),
    (
        ["run", "steps", "--velocity-estimator", "observer", "--estimator-force-noise-n", "1", "--dump-config"],
        ("--estimator-force-noise-n",),
        [],
    ),
    (["run", "steps", "--estimator-disturbance", "--dump-config"], ("--estimator-disturbance",), []),
    (["run", "steps", "--estimator-friction", "--dump-config"], ("--estimator-friction",), []),
    (["run", "steps", "--drift-tau-s", "10", "--dump-config"], ("--drift-tau-s",), []),
    (["run", "steps", "--drift-shape", "ramp", "--dump-config"], ("--drift-shape",), []),
    (["run", "steps", "--drift-t0-s", "5", "--dump-config"], ("--drift-t0-s",), []),
    (["run", "steps", "--ripple-wavelength-m", "0.01", "--dump-config"], ("--ripple-wavelength-m",), []),
    (["run", "steps", "--friction-seed", "3", "--dump-config"], ("--friction-seed",), []),
    (["run", "steps", "--encoder-counts", "4096", "--dump-config"], ("--encoder-counts",), []),
    (["run", "steps", "--velocity-filter-s", "0.001", "--dump-config"], ("--velocity-filter-s",), []),
    (["run", "steps", "--friction-param-x", "stiffness_n_per_m=3e5", "--dump-config"], ("stiffness_n_per_m",), []),
    (["run", "steps", "--model-params", "nominal", "--dump-config"], ("--model-params",), []),
    (
        ["run", "steps", "--compensator", "model", "--model-params", "nominal", "--nominal", "w.json", "--dump-config"],
        ("--nominal", "--model-params"),
        W,
    ),
    (["run", "--dump-config"], ("PATH",), []),
    (["run", "--config", "nope.toml", "steps"], ("nope.toml",), []),
    (
        ["run", "steps", "--repeats", "2", "--seed", "1", "--friction-seed", "1", "--dump-config"],
        ("--friction-seed",),
        [],
    ),
    (["compare", "--path", "steps", "--feed-sweep", "0.1,0.2", "--out", "o"], ("--feed-sweep",), []),
    (["compare", "--compensator", "", "--out", "o"], ("--compensator",), []),
    (["compare", "--compensator", ",", "--out", "o"], ("--compensator",), []),
    (["compare", "--compensator", "none", "--weights", "w.json", "--out", "o"], ("--weights",), W),
    (["circular-test", "--compensator", "none", "--model-params", "nominal", "--out", "o"], ("--model-params",), []),
    (["identify", "--experiment", "stribeck", "--from-csv", "log.csv", "--out", "o"], ("--from-csv",), []),
    (["identify", "--out", "o"], ("--experiment", "--from-csv"), []),
    (["identify", "--experiment", "stribeck", "--columns", "t=Time", "--out", "o"], ("--columns",), []),
    (["identify", "--experiment", "stribeck", "--kt", "2", "--out", "o"], ("--kt",), []),
    (["identify", "--experiment", "stribeck", "--law", "lugre", "--out", "o"], ("lugre", "--law"), []),
    (["identify", "--experiment", "stribeck", "--units", "t=ms", "--out", "o"], ("--units",), []),
    (
        ["identify", "--experiment", "stribeck", "--log-format", "f.toml", "--out", "o"],
        ("--log-format",),
        [("text", "f.toml", "[log]\nkt = 1.0\n")],
    ),
    (["bench", "--quick", "--duration", "1"], ("--duration", "--quick"), []),
    (["bench", "--quick", "--rounds", "2"], ("--rounds", "--quick"), []),
    (["video", "steps", "--weights", "w.json", "--out", "v.gif"], ("--weights",), W),
    (["sweep", "s.toml", "--address", "127.0.0.1:6379", "--out", "o"], ("--address",), []),
    (["train", "--quick", "--steps", "5"], ("--steps", "--quick"), []),
    (["train", "--quick", "--friction-axis", "y", "--out", "w2.json"], ("--friction-axis",), []),
    (["train", "--quick", "--estimator-force-noise-n", "1", "--out", "w2.json"], ("--estimator-force-noise-n",), []),
    (["train", "--quick", "--estimator-disturbance", "--out", "w2.json"], ("--estimator-disturbance",), []),
    (["train", "--quick", "--sensors", "encoder", "--out", "w2.json"], ("--sensors",), []),
    (["loop", "--compensator", "nn"], ("--compensator",), []),
    (["loop", "--friction", "lugre", "--out", "o"], ("--friction",), []),
    (["compare-plants", "--out", "o"], ("--out",), []),
    (
        ["reproduce", "--circle-duration", "5.1", "--steps-duration", "2", "--weights", "nope.json", "--out", "o"],
        ("nope.json",),
        [],
    ),
    (
        [
            "robustness",
            "--cases",
            "karnopp",
            "--repeats",
            "1",
            "--engine",
            "python",
            "--workers",
            "1",
            "--out",
            "o",
            "--seed",
            "-2",
        ],
        ("--seed",),
        [],
    ),
]


def fam_combos(rng: random.Random) -> list[Case]:
    cases = []
    for argv, tokens, files in COMBOS:
        extra = needs("sweep") if argv[0] == "sweep" else []
        extra += [("text", "log.csv", si_log())] if "log.csv" in argv else []
        cases.append(
            Case("combo", [*argv, "--quiet"] if argv[0] != "train" else argv, "refuse", tokens, files=files + extra)
        )
    return cases


GLOBAL = [
    ([], "refuse", ("COMMAND", "command")),
    (["bogus"], "refuse", ("bogus",)),
    (["run", "--bogus"], "refuse", ("--bogus",)),
    (["--version", "extra"], "either", ("extra",)),  # argparse's --version ends at once, as every tool's does
    (["--print-completion", "nosh"], "refuse", ("nosh",)),
    (["run", "steps", "extra", "--dump-config"], "refuse", ("extra",)),
    (["run", "steps", "--dur", "2", "--dump-config"], "either", ("--dur",)),
    (["run", "steps", "--d", "2", "--dump-config"], "refuse", ("--d",)),
    (["run", "steps", "--kp", "6", "--kp", "7", "--dump-config"], "either", ("--kp",)),
    (["run", "steps", "--quiet", "--quiet", "--dump-config"], "accept", ()),
    (["train", "--bogus"], "refuse", ("--bogus",)),
    (["train", "positional"], "refuse", ("positional",)),
    (["run", "steps", "--", "--dump-config"], "refuse", ("--dump-config", "--")),
    (["RUN", "steps"], "refuse", ("RUN",)),
    (["run", "Steps", "--dump-config"], "refuse", ("Steps",)),
    (["run", "\x7f", "--dump-config"], "refuse", ("\x7f", "PATH")),
]


def fam_global(rng: random.Random) -> list[Case]:
    return [Case("global", argv, expect, tokens, check=None) for argv, expect, tokens in GLOBAL]


# -- the other commands' own options ------------------------------------------------------------------------------

TRAIN_VALUES = {
    "--hidden": ["0", "5,", ",", "5,-1", "257", "1,2,3,4,5,6,7,8", "5.5", "", "5;5", " 5 ", "8,8"],
    "--optimizer": ["Adam", "rmsprop", "", "sgd"],
    "--lr": ["nan", "0", "-1", "1e308", "1e6", "1e-310"],
    "--lr-final-fraction": ["-0.1", "1.5", "nan", "0", "1"],
    "--friction": ["bogus", "x.json", "lugre", "frictionless", "KARNOPP"],
    "--friction-axis": ["z", "X", ""],
    "--velocity-estimator": ["bogus", "kalman", "Observer"],
    "--input-scale-m-s": ["0", "1e7", "-0.1"],
    "--output-scale-n": ["-1", "inf"],
    "--friction-scale": ["0", "nan", "1e-310"],
    "--estimator-force-noise-n": ["-1", "nan"],
}
TRAIN_BAD = {
    "0",
    "5,",
    ",",
    "5,-1",
    "257",
    "1,2,3,4,5,6,7,8",
    "5.5",
    "",
    "5;5",
    "Adam",
    "rmsprop",
    "nan",
    "-1",
    "1e308",
    "-0.1",
    "1.5",
    "bogus",
    "x.json",
    "KARNOPP",
    "z",
    "X",
    "Observer",
    "1e7",
    "inf",
}


def fam_train(rng: random.Random) -> list[Case]:
    cases = []
    for option, values in TRAIN_VALUES.items():
        for value in pick(rng, values, 3):
            bad = value in TRAIN_BAD and not (option == "--lr-final-fraction" and value == "0")
            bad = bad or (option == "--lr" and value == "0")
            bad = bad or (value == "0" and option in ("--input-scale-m-s", "--friction-scale"))
            argv = on("train", [f"{option}={value}"])
            cases.append(
                Case(
                    "train",
                    argv,
                    "refuse" if bad else "either",
                    (option.lstrip("-"), option.lstrip("-").replace("-", "_"), value.strip()[:30]),
                    check=("file", "w.json"),
                )
            )
    return cases


VIDEO_VALUES = {
    "--fps": ["0", "nan", "1e308", "1e-310", "0.001", "-5", "1000", "29.97", "1_0"],
    "--size": [
        "0x0",
        "65x64",
        "64X64",
        "1e3x64",
        "-64x64",
        "64x",
        "x",
        "640x480x3",
        " 64x64",
        "64x64 ",
        "2000x2000",
        "0x64",
        "128x64",
    ],
    "--duration": ["0", "nan", "1e308", "1e-310", "0.001"],
    "--compare": ["none,none", "", "nn,bogus", ",", "none,dob"],
    "--camera": ["top", "TOP", ""],
    "--gl": ["egl", "glx"],
}
VIDEO_OK = {
    "64X64",
    "29.97",
    "1_0",
    "1000",
    "128x64",
    "none,none",
    "none,dob",
    "top",
    "egl",
    "0.001",
    " 64x64",
    "64x64 ",
}


def fam_video(rng: random.Random) -> list[Case]:
    cases = []
    for option, values in VIDEO_VALUES.items():
        for value in pick(rng, values, 4):
            expect = "either" if value in VIDEO_OK else "refuse"
            argv = on("video", option_words(rng, option, value))
            cases.append(
                Case(
                    "video",
                    argv,
                    expect if option != "--gl" else "refuse|fail|either",
                    (option.lstrip("-"), option.lstrip("-").replace("-", "_"), value.strip()[:30]),
                    check=("file", "v.gif"),
                )
            )
    for workers in ("0", "1000", "1.5"):
        cases.append(Case("video", on("video", ["--workers", workers]), "refuse", ("workers", workers)))
    return cases


COMMAND_VALUES = [  # (command, option, values, the values that may be accepted)
    ("loop", "--kp", ["1e-310", "1e308", "1e9", "-1", "nan"], {"1e-310", "1e9"}),
    ("loop", "--kv", ["0", "1e-9", "inf"], {"1e-9"}),
    ("loop", "--ti", ["1e-12", "1e12", "-0"], {"1e-12", "1e12"}),
    ("loop", "--kp-x", ["1e6", "0"], {"1e6"}),
    ("compare-plants", "--duration", ["nan", "0", "-1", "1e308", "1e-310", "0.0001"], {"1e-310", "0.0001"}),
    ("compare-plants", "--fine-substeps", ["0", "1.5", BIG_INT, "-3"], set()),
    ("bench", "--duration", ["nan", "0", "-1", "1e308", "1e9", ""], set()),
    ("reproduce", "--circle-duration", ["nan", "0", "1", "1e308", "4"], set()),
    ("reproduce", "--steps-duration", ["nan", "-1", "0.01", "1e9"], set()),
    (
        "robustness",
        "--cases",
        ["", "bogus", "karnopp,karnopp", "friction +20%", "KARNOPP", ",", "karnopp,"],
        {"karnopp,karnopp", "friction +20%", "karnopp,"},
    ),
    ("robustness", "--engine", ["python", "slow"], {"python"}),
    ("compare", "--feed-sweep", ["0.1,nan", "", ",", "-0.1", "1e308", "0.1,0.1"], {"0.1,0.1"}),
    ("compare", "--compensator", ["none,none", "none,bogus", "nn+dob", "none,,nn"], {"none,none", "nn+dob"}),
    ("compare", "--path", ["circle", "Circle", ""], {"circle"}),
    ("circular-test", "--radius", ["nan", "0", "1e308", "0.05"], {"0.05"}),
    ("circular-test", "--feed", ["0", "inf", "1e-310", "0.1"], {"0.1"}),
    ("circular-test", "--compensator", ["none,none", "nn,", "bogus"], {"none,none", "nn,"}),
    ("identify-exp", "--experiment", ["circle", "Stribeck", ""], {"circle"}),
]


def fam_commands(rng: random.Random) -> list[Case]:
    cases = []
    for command, option, values, maybe in COMMAND_VALUES:
        for value in values:
            argv = on(command, option_words(rng, option, value))
            if command == "bench":
                argv = ["bench", "--quiet", "--rounds", "1", *option_words(rng, option, value)]
            if command == "compare" and option == "--path" and value == "circle":
                argv = with_options(argv, ["--duration", "5.1"])
            expect = "either" if value in maybe else "refuse"
            cases.append(
                Case(
                    "command-option",
                    argv,
                    expect,
                    (option.lstrip("-"), option.lstrip("-").replace("-", "_"), value.strip()[:30]),
                    files=needs(command),
                    check=("status0",),
                )
            )
    return cases


# -- accepted unusual values, run for real: the outputs must be sane -------------------------------------------------

REAL_VALUES = ["1e-9", "0.2", "1_000", "+2", "\u0663", " 0.2 ", ".5", "5.", "0.1e1", "1e9", "-0", "1e-310"]


def fam_real_runs(rng: random.Random) -> list[Case]:
    cases = []
    keys = [k for k in run_keys("float") if k.section != "path" or k.dotted in ("path.amplitude_m", "path.period_s")]
    for _ in range(24):
        key, value = rng.choice(keys), rng.choice(REAL_VALUES)
        if bad_float(value, key.positive):
            continue
        argv = [*RUN, *NEEDS.get(key.dotted, []), *option_words(rng, key.option, value)]
        if key.dotted == "run.duration_s":
            argv = with_options(argv, [f"--duration={value}"])
        cases.append(
            Case("real-run", argv, "either", tokens_of(key.option, value), check=("metrics", key.dotted, float(value)))
        )
    for options in (
        ["--format", "csv,parquet"],
        ["--repeats", "2"],
        ["--stream"],
        ["--engine", "python"],
        ["--compensator", "nn"],
        ["--compensator", "plug.py:DEMO_COULOMB"],
        ["--friction", "plug.py:DEMO_FRICTION"],
        ["--compensator", "broken.py:X"],
    ):
        expect = "refuse|fail" if "broken.py:X" in options else "accept"
        cases.append(
            Case(
                "real-run",
                [*RUN, *options],
                expect,
                ("broken.py", "compensator"),
                files=plugin_files(),
                check=("metrics",),
            )
        )
    return cases


REQUIRES = [
    ("G_ratio_hi<=", "refuse"),
    ("foo<=1", "refuse"),
    ("settle_m<=nan", "refuse"),
    ("bogus:settle_m<=1", "refuse"),
    ("settle_m=<1", "refuse"),
    ("<=1", "refuse"),
    ("", "refuse"),
    ("settle_m<=1e308", "accept"),
    ("none:settle_m<=0", "fail"),
    ("settle_m_std<=1", "either"),  # one run: its spread is 0, and the bound holds
    ("settle_m <= 1", "accept"),
    ("settle_m<=" + BIG_INT, "either"),
]


def fam_require(rng: random.Random) -> list[Case]:
    cases = []
    for expr, expect in REQUIRES:
        argv = on("compare", [f"--require={expr}"])
        cases.append(
            Case(
                "require",
                argv,
                expect,
                ("--require", "require", expr[:20] or "require"),
                check=("file", "o/compare.json"),
            )
        )
    return cases


# -- the Python API, under python -c --------------------------------------------------------------------------------

API = [  # (snippet, expectation, tokens, exception types that are a fair refusal)
    ("xytable.Scenario(duration_s=float('nan'))", "refuse", ("duration", "nan"), ()),
    ("xytable.Scenario().replace(**{'path.radius_m': '0.1'})", "refuse", ("radius_m", "0.1"), ()),
    ("xytable.Scenario().replace(**{'path.radius_m': True})", "refuse", ("radius_m", "True"), ()),
    ("xytable.Scenario().replace(**{'path.radius_m': 10**400})", "refuse", ("radius_m",), ()),
    ("xytable.Scenario().replace(**{'nope.key': 1})", "refuse", ("nope.key",), ("TypeError",)),
    ("xytable.Scenario().replace(radius_m=0.2)", "refuse", ("radius_m",), ("TypeError",)),
    ("xytable.run('bogus')", "refuse", ("bogus",), ()),
    ("xytable.run(42)", "refuse", ("42", "int"), ("TypeError",)),
    ("xytable.run('steps', duration_s=-1)", "refuse", ("duration", "-1"), ()),
    ("xytable.run('steps', duration_s=float('inf'))", "refuse", ("duration", "inf"), ()),
    ("xytable.run('steps', plant='analytic', duration_s=1, engine='warp')", "refuse", ("warp",), ()),
    ("xytable.run('steps', plant='analytic', duration_s=1, compensator='bogus')", "refuse", ("bogus",), ()),
    ("xytable.run('steps', plant='analytic', duration_s=1, friction=3)", "refuse", ("friction", "3"), ("TypeError",)),
    ("xytable.run('steps', plant='analytic', duration_s=True)", "refuse", ("duration", "True"), ()),
    ("xytable.run('steps', plant='analytic', duration_s=1, nope=1)", "refuse", ("nope",), ("TypeError",)),
    ("xytable.load_run('missing')", "refuse", ("missing",), ()),
    ("xytable.load_run('.')", "refuse", ("metrics", "."), ()),
    ("xytable.load_run('f')", "refuse", ("f",), ()),
    (
        "xytable.load_run('d')",
        "refuse",
        ("metrics.json",),
        (),
    ),
    (
        "xytable.load_run('e')",
        "refuse",
        ("metrics.json",),
        (),
    ),
    (
        "r = xytable.run('steps', plant='analytic', duration_s=1); xytable.save_run(r, 'o'); xytable.save_run(r, 'o')",
        "refuse",
        ("o",),
        (),
    ),
    (
        "r = xytable.run('steps', plant='analytic', duration_s=1); xytable.save_run(r, 'o', formats=['xls'])",
        "refuse",
        ("xls",),
        (),
    ),
    ("from xytable.batch import run_batch; print(run_batch([]))", "either", (), ()),
    ("from xytable.batch import run_batch; run_batch(['steps'])", "refuse", ("steps", "Scenario"), ("TypeError",)),
    ("from xytable.batch import run_batch; run_batch([None])", "refuse", ("None", "Scenario"), ("TypeError",)),
    (
        "from xytable.batch import run_batch; s = xytable.Scenario.from_names('steps', plant='analytic', "
        "duration_s=1); run_batch([s], workers=0)",
        "refuse",
        ("workers", "0"),
        (),
    ),
    ("xytable.Params().with_changes(table={'mass_kg': -1})", "refuse", ("mass", "-1"), ("TypeError",)),
    ("xytable.Params().with_changes(controller={'kp_per_s': float('nan')})", "refuse", ("kp_per_s", "nan"), ()),
    ("from xytable.control.nn_weights import load_weights; load_weights('.')", "refuse", (".", "weights"), ()),
    ("xytable.FrictionParams(static_pos_n=float('nan'))", "refuse", ("static_pos_n", "nan"), ()),
    (
        "xytable.Scenario.from_names('steps', plant='analytic', duration_s=1).replace(**{'run.repeats': 0})",
        "refuse",
        ("repeats", "0"),
        (),
    ),
]


API_FILES = [
    ("text", "f", "x"),
    ("dir", "d"),
    ("text", "d/metrics.json", "{"),
    ("dir", "e"),
    ("text", "e/metrics.json", "[]"),
]


def fam_api(rng: random.Random) -> list[Case]:
    cases = [Case("api", None, e, t, api=snippet, api_ok=ok, files=API_FILES) for snippet, e, t, ok in API]
    for case in cases:
        if case.api.count("save_run(r, 'o')") == 2:  # the first save's directory is the snippet's own
            case.leaves = ("o",)
    return cases


FAMILIES: list[Family] = [
    fam_run_floats,
    fam_run_ints,
    fam_other_ints,
    fam_names,
    fam_friction_params,
    fam_out_dirs,
    fam_file_outs,
    fam_in_paths,
    fam_toml_types,
    fam_toml_shapes,
    fam_weights,
    fam_identify_logs,
    fam_identify_options,
    fam_circular,
    fam_sweep,
    fam_combos,
    fam_global,
    fam_train,
    fam_video,
    fam_commands,
    fam_real_runs,
    fam_require,
    fam_api,
]


def all_cases(seed: int) -> list[Case]:
    """Every family's cases, drawn from one RNG seeded with ``seed``; each named FAMILY-NNN."""
    rng = random.Random(seed)
    cases = []
    for family in FAMILIES:
        made = family(random.Random(rng.getrandbits(64)))
        for i, case in enumerate(made):
            case.id = f"{case.family}-{i:03d}"
        cases += made
    return cases
