"""A seeded fuzz of xytable's bad and unusual input: each case one command line (or API snippet) in a fresh empty
directory, classified by how it ended.

    python scripts/fuzz_inputs.py [--seed N] [--only PATTERN] [--jobs 1] [--report FILE.json] [--list]

The cases are made by the families of scripts/fuzz_cases.py.  Classes: refused (exit 2, the message names what
was given, short, no traceback, nothing left behind), sound (an accepted run whose outputs are sane, or exit 1
on a deliberate failure), traceback, bug (exit 1 saying "a bug in xytable" for the user's input), leftover (files
left after a refusal), hang (timeout), poor (exit 2 but the message does not name the input, or is long),
silent-wrong (exit 0 for input that should have been refused, or an output that does not say what was asked),
status (any other exit status).  Run it on one core: ``taskset -c 0 python scripts/fuzz_inputs.py``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path[:0] = [str(REPO), str(HERE)]

from fuzz_cases import Case, all_cases  # noqa: E402

MAX_LINES, MAX_CHARS = 6, 1000
GOOD = ("refused", "sound")


@dataclass
class Outcome:
    id: str
    family: str
    command: str
    expect: str
    klass: str
    status: int | None
    seconds: float
    reason: str
    stderr: list[str]
    note: str
    files: list[str]


# -- the case's directory -------------------------------------------------------------------------------------------


def make_files(root: Path, files: list[tuple]) -> None:
    """The case's fixtures: text, bytes, dir, link (to a target), fifo, copy (of a file)."""
    for kind, name, *payload in files:
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if kind == "text":
            path.write_text(payload[0])
        elif kind == "bytes":
            path.write_bytes(payload[0])
        elif kind == "dir":
            path.mkdir(exist_ok=True)
        elif kind == "link":
            os.symlink(payload[0], path)
        elif kind == "fifo":
            os.mkfifo(path)
        elif kind == "copy":
            shutil.copy(payload[0], path)
        else:
            raise ValueError(f"unknown fixture kind {kind!r}")


def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry under ``root`` (links not followed): its type, size and modification time."""
    seen = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            st = path.lstat()
            seen[str(path.relative_to(root))] = (st.st_mode, st.st_size, st.st_mtime_ns)
    return seen


def changes(before: dict[str, tuple], after: dict[str, tuple]) -> list[str]:
    new = [f"+{p}" for p in after if p not in before]
    gone = [f"-{p}" for p in before if p not in after]
    changed = [f"~{p}" for p in after if p in before and after[p] != before[p] and not stat.S_ISDIR(after[p][0])]
    return sorted(new + gone + changed)


# -- running one case ---------------------------------------------------------------------------------------------

API_WRAPPER = """\
import sys
import xytable
from xytable.core.validate import InputError
try:
{body}
except Exception as exc:
    print(f"{{type(exc).__name__}}: {{exc}}", file=sys.stderr)
    sys.exit(2 if isinstance(exc, InputError) or type(exc).__name__ in {ok!r} else 3)
"""


def command_of(case: Case) -> list[str]:
    if case.api is not None:
        body = textwrap.indent(case.api.replace("; ", "\n"), "    ")
        return [sys.executable, "-c", API_WRAPPER.format(body=body, ok=tuple(case.api_ok))]
    return [sys.executable, "-m", "xytable.cli", *case.argv]


def environment(cache: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(PYTHONPATH=str(REPO), MUJOCO_GL="osmesa", XYTABLE_CACHE_DIR=cache, PYTHONDONTWRITEBYTECODE="1")
    env.pop("XYTABLE_DEBUG", None)
    return env


def execute(cmd: list[str], cwd: Path, env: dict, timeout: float) -> tuple[int | None, str, str, float]:
    """The command's status (None on timeout), stdout and stderr; a timed-out one is killed with its group."""
    t0 = time.monotonic()
    proc = subprocess.Popen(
        cmd,
        cwd=cwd,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout)
        status: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        status = None
    return status, out.decode(errors="replace"), err.decode(errors="replace"), time.monotonic() - t0


def run_case(case: Case, cache: str) -> Outcome:
    with tempfile.TemporaryDirectory(prefix="xyfuzz-") as tmp:
        root = Path(tmp)
        make_files(root, case.files)
        before = snapshot(root)
        cmd = command_of(case)
        status, out, err, seconds = execute(cmd, root, environment(cache), case.timeout)
        left = [p for p in changes(before, snapshot(root)) if p[1:].split("/")[0] not in case.leaves]
        klass, reason = classify(case, status, out, err, left, root)
        shown = cmd[3:] if case.api is None else ["python", "-c", case.api]
        return Outcome(
            case.id,
            case.family,
            ("xytable " if case.api is None else "") + shlex.join(shown),
            case.expect,
            klass,
            status,
            round(seconds, 2),
            reason,
            err.splitlines()[:8],
            case.note,
            [f[1] for f in case.files],
        )


# -- classifying ----------------------------------------------------------------------------------------------------


def message_lines(err: str) -> list[str]:
    """stderr without argparse's usage block (usage: ... up to the error line) and blank lines."""
    lines = err.splitlines()
    if lines and lines[0].startswith("usage:"):
        at = next((i for i, line in enumerate(lines) if ": error:" in line), len(lines))
        lines = lines[at:]
    return [line for line in lines if line.strip()]


def names_input(case: Case, err: str) -> bool:
    folded = err.casefold()
    return not case.tokens or any(t.strip().casefold() in folded for t in case.tokens if t.strip())


def classify(case: Case, status: int | None, out: str, err: str, left: list[str], root: Path) -> tuple[str, str]:
    expects = set(case.expect.split("|"))
    if status is None:
        return "hang", f"no exit within {case.timeout:g} s"
    if "Traceback" in err or status == 3:
        return "traceback", (message_lines(err) or ["?"])[-1][:200]
    if status == 2:
        return refusal(case, err, left)
    if status == 1:
        if re.search(r"bug in xytable|internal error", err):
            return "bug", "exit 1 with a bug message"
        if "fail" in expects:
            return "sound", "a deliberate failure, exit 1"
        return "status", "exit 1 for input the user gave"
    if status == 0:
        if expects == {"refuse"} or expects == {"fail"}:
            return "silent-wrong", f"exit 0 where {case.expect} was expected"
        return accepted(case, out, err, root, left)
    return "status", f"exit {status}"


def refusal(case: Case, err: str, left: list[str]) -> tuple[str, str]:
    if left:
        return "leftover", "left after the refusal: " + ", ".join(left[:5])
    lines = message_lines(err)
    text = "\n".join(lines)
    if not names_input(case, err):
        return "poor", f"the message names none of {list(case.tokens)[:4]}"
    if len(lines) > MAX_LINES or len(text) > MAX_CHARS:
        return "poor", f"the message is {len(lines)} lines, {len(text)} chars"
    if case.expect == "accept":
        return "refused", "refused by name (the fuzz expected it to be accepted: see the message)"
    return "refused", "refused by name"


def accepted(case: Case, out: str, err: str, root: Path, left: list[str]) -> tuple[str, str]:
    if any(Path(p.lstrip("+~-")).name == "MUJOCO_LOG.TXT" for p in left):
        return "leftover", "MUJOCO_LOG.TXT written"
    if case.check is None or case.check[0] == "status0":
        return "sound", "accepted"
    problem = CHECKS[case.check[0]](case.check[1:], out, root)
    return ("silent-wrong", problem) if problem else ("sound", "accepted, and its output says what was asked")


# -- what an accepted run's output must show ----------------------------------------------------------------------


def lookup(doc: dict, dotted: str):
    node = doc
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return KeyError
        node = node[part]
    return node


def same(got, want) -> bool:
    if isinstance(want, float) and isinstance(got, int | float) and not isinstance(got, bool):
        return math.isclose(got, want, rel_tol=1e-9, abs_tol=0.0) or (got == want)
    return got == want


def check_dump(args: tuple, out: str, root: Path) -> str:
    dotted, want = args
    try:
        doc = tomllib.loads(out)
    except tomllib.TOMLDecodeError as exc:
        return f"--dump-config printed no TOML ({exc})"
    got = lookup(doc, dotted)
    if got is KeyError and dotted.startswith("controller_"):
        return ""  # a per-axis key equal to the shared one is written once
    if got is KeyError or not same(got, want):
        return f"the dumped scenario has {dotted} = {got if got is not KeyError else 'nothing'}, not {want!r}"
    return ""


def numbers(node) -> list[float]:
    if isinstance(node, dict):
        return [v for x in node.values() for v in numbers(x)]
    if isinstance(node, list):
        return [v for x in node for v in numbers(x)]
    return [node] if isinstance(node, float) else []


def check_metrics(args: tuple, out: str, root: Path) -> str:
    path = root / "o" / "metrics.json"
    if not path.is_file():
        return "exit 0 but no o/metrics.json"
    bad = [v for v in numbers(json.loads(path.read_text())) if not math.isfinite(v)]
    if bad:
        return f"metrics.json holds {len(bad)} non-finite numbers"
    if args and (root / "o" / "scenario.toml").is_file():
        return check_dump(args, (root / "o" / "scenario.toml").read_text(), root)
    return ""


def check_file(args: tuple, out: str, root: Path) -> str:
    return "" if (root / args[0]).exists() else f"exit 0 but no {args[0]}"


def check_rows(args: tuple, out: str, root: Path) -> str:
    path = root / args[0]
    if not path.is_file():
        return f"exit 0 but no {args[0]}"
    return "" if len(path.read_text().splitlines()) >= 2 else f"{args[0]} has no rows"


def check_html(args: tuple, out: str, root: Path) -> str:
    path = root / args[0]
    if not path.is_file():
        return f"exit 0 but no {args[0]}"
    return "report.html holds the --machine text as raw HTML" if "<script>alert" in path.read_text() else ""


CHECKS = {"dump": check_dump, "metrics": check_metrics, "file": check_file, "rows": check_rows, "html-safe": check_html}


# -- the whole fuzz -------------------------------------------------------------------------------------------------


def selected(seed: int, only: str | None) -> list[Case]:
    cases = all_cases(seed)
    if only:
        pattern = re.compile(only)
        cases = [c for c in cases if pattern.search(c.id) or pattern.search(c.family)]
    return cases


def report_line(o: Outcome) -> str:
    head = (
        f"[{o.klass}] {o.id} ({o.note}) exit {o.status} in {o.seconds:g} s: {o.reason}"
        if o.note
        else (f"[{o.klass}] {o.id} exit {o.status} in {o.seconds:g} s: {o.reason}")
    )
    stderr = "".join(f"\n    | {line[:300]}" for line in o.stderr[:5])
    return f"{head}\n    $ {o.command[:600]}{stderr}"


def fuzz(cases: list[Case], jobs: int, cache: str) -> list[Outcome]:
    outcomes: list[Outcome] = []

    def one(case: Case) -> Outcome:
        o = run_case(case, cache)
        if o.klass not in GOOD:
            print(report_line(o), flush=True)
        return o

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for i, o in enumerate(pool.map(one, cases), start=1):
            outcomes.append(o)
            if i % 50 == 0:
                print(f"... {i}/{len(cases)} cases", file=sys.stderr, flush=True)
    return outcomes


def summary(outcomes: list[Outcome]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for o in outcomes:
        counts[o.klass] = counts.get(o.klass, 0) + 1
    return dict(sorted(counts.items(), key=lambda kv: -kv[1]))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=0, help="the RNG seed of the values (default 0)")
    p.add_argument("--only", help="a regular expression: run the cases whose id or family it matches")
    p.add_argument("--jobs", type=int, default=1, help="cases at once (default 1)")
    p.add_argument("--report", type=Path, help="write every outcome as JSON to this file")
    p.add_argument("--list", action="store_true", help="list the cases and stop")
    p.add_argument(
        "--cache", default=os.environ.get("XYTABLE_CACHE_DIR", str(Path(tempfile.gettempdir()) / "xytable-fuzz-cache"))
    )
    args = p.parse_args(argv)
    cases = selected(args.seed, args.only)
    if args.list:
        for c in cases:
            print(c.id, c.expect, shlex.join(c.argv) if c.argv is not None else c.api)
        return 0
    print(f"{len(cases)} cases, seed {args.seed}", file=sys.stderr)
    t0 = time.monotonic()
    outcomes = fuzz(cases, max(1, args.jobs), args.cache)
    counts = summary(outcomes)
    print(
        f"\n{len(outcomes)} cases in {time.monotonic() - t0:.0f} s: " + ", ".join(f"{k} {v}" for k, v in counts.items())
    )
    if args.report:
        doc = {
            "seed": args.seed,
            "only": args.only,
            "cases": len(outcomes),
            "counts": counts,
            "outcomes": [asdict(o) for o in outcomes],
        }
        args.report.write_text(json.dumps(doc, indent=1) + "\n")
    return 0 if all(o.klass in GOOD for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
