"""Mutated ``sailnav`` command lines, cheap when they are valid.

:func:`make_cli_case` builds, for one subcommand, a valid and cheap invocation (a 1 s run
of a tiny scenario with line-of-sight guidance, ``simulate --duration 1``, ``plan
--reference 1``, a one-seed study run serially, ...) and then mutates it: a number
replaced by a negative, zero, NaN, inf, 1e300, 2**64 or a string, a value missing, an
unknown flag, a file argument that is missing, a directory, binary or a mutated file (from
:mod:`strategies`), ``--out`` at a file, under a file, in an unwritable place or through
``..``. ``demo`` and ``reproduce`` have no cheap valid form, so they always get at least one
bad argument: a call that starts computing anyway runs into the time limit (a defect: bad
input must be refused before any computation).
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from .strategies import _TESTDATA, PLANNER_BASE, Case, _read, make_case, write_case

__all__ = ["COMMANDS", "TIME_LIMITS", "CliCase", "allowed_outputs", "make_cli_case",
           "prepare_workspace"]

COMMANDS = ("demo", "run", "reproduce", "study", "simulate", "polar", "plan", "analyze",
            "scenarios", "report")

TIME_LIMITS = {"demo": 8.0, "reproduce": 8.0, "run": 30.0, "study": 30.0,
               "simulate": 20.0, "polar": 25.0, "plan": 25.0, "analyze": 45.0,
               "scenarios": 10.0, "report": 10.0}
"""Wall-clock limit of one call (s): above it the call counts as a hang."""

BAD_NUMBERS = ("-1", "0", "nan", "inf", "-inf", "1e300", str(2**64), "abc", "", "-0",
               "0x10", "½", "1e-300", "-1e300", "9" * 400)
"""Replacement values of numeric arguments."""

UNKNOWN = ("--bogus", "--out=", "-x", "--seed", "--", "--help")


def _fast_scenario() -> dict[str, Any]:
    sc = _read(_TESTDATA / "tiny_scenario.toml")
    sc["duration"] = 1.0
    sc["planner"].update({"r_max": 30.0, "dtheta_deg": 10.0, "controls": 12})
    return sc


def _fast_study() -> dict[str, Any]:
    st = _read(_TESTDATA / "tiny_study.toml")
    st.update({"n_seeds": 1, "scenarios": ["fast_scenario.toml"]})
    st["controllers"] = st["controllers"][:1]
    st["statistics"] = {"bootstrap": 100}
    return st


@dataclass
class CliCase:
    """One command line and what it was made of."""

    command: str
    argv: list[str]
    notes: list[str] = field(default_factory=list)
    file_case: Case | None = None

    def describe(self) -> str:
        """One line: the notes, then the arguments."""
        return f"sailnav {' '.join(self.argv)}   [{'; '.join(self.notes)}]"


def allowed_outputs(argv: list[str], cwd: Path) -> list[Path]:
    """Where a call may create files: its last ``--out`` (argparse keeps the last one; no
    ``--out``: the default ``out/...`` under the working directory) and the folders of
    ``analyze``'s ``--output`` and ``--latex`` files."""
    outs: list[Path] = []
    last: str | None = None
    for i, a in enumerate(argv):
        for flag in ("--out", "--output", "-o", "--latex"):
            if a == flag and i + 1 < len(argv):
                val = argv[i + 1]
            elif a.startswith(flag + "=") and flag.startswith("--"):
                val = a[len(flag) + 1:]
            else:
                continue
            p = Path(val) if val else Path(".")
            p = p if p.is_absolute() else cwd / p
            if flag == "--out":
                last = str(p)
                # "a/sub/../out" makes the OS create a/sub on the way: allowed, it was named
                parts = p.parts
                outs += [Path(*parts[:k]) for k in range(1, len(parts)) if parts[k] == ".."]
            else:
                outs.append(p.parent)
    outs.append(Path(last) if last is not None else cwd / "out")
    if argv[:2] == ["scenarios", "copy"]:
        # a copy goes to its DEST (the positional after NAME), or under the working directory
        pos = [a for a in argv[2:] if not a.startswith("-")]
        dest = Path(pos[1]) if len(pos) > 1 and pos[1] else None
        outs.append(cwd if dest is None else dest if dest.is_absolute() else cwd / dest)
    return outs


@dataclass
class Workspace:
    """Folders of one call: ``root`` holds ``in`` (inputs), ``work`` (cwd) and ``out``."""

    root: Path
    inp: Path
    cwd: Path
    out: Path


def prepare_workspace(root: Path) -> Workspace:
    """Create the folders and the valid input files of one call under ``root``."""
    root = root.resolve()
    inp, cwd = root / "in", root / "work"
    inp.mkdir(parents=True, exist_ok=True)
    cwd.mkdir(exist_ok=True)
    (inp / "studies").mkdir(exist_ok=True)
    (inp / "afile").write_text("not a folder\n")
    (inp / "binary.toml").write_bytes(bytes(range(256)) * 4)
    (inp / "adir.toml").mkdir(exist_ok=True)
    (inp / "studies" / "fast_scenario.toml").write_text(tomli_w.dumps(_fast_scenario()))
    return Workspace(root, inp, cwd, cwd / "out")


def _file_arg(ws: Workspace, ch: Any, kind: str, valid: Path, notes: list[str],
              bases: list | None = None) -> tuple[str, Case | None]:
    """A file argument: the valid file, a mutated one, missing, a directory or binary."""
    what = ch.choice(("valid", "valid", "mutated", "mutated", "missing", "dir", "binary"))
    if what == "valid":
        return str(valid), None
    if what == "missing":
        notes.append(f"{kind} file missing")
        return str(ws.inp / "missing.toml"), None
    if what == "dir":
        notes.append(f"{kind} file is a directory")
        return str(ws.inp / "adir.toml"), None
    if what == "binary":
        notes.append(f"{kind} file is binary")
        return str(ws.inp / "binary.toml"), None
    case = make_case(kind, ch, bases)
    path = write_case(case, ws.inp, stem=f"mut_{kind}")
    if kind == "study":  # write_case replaced the side files: put the fast scenario back
        (ws.inp / "studies" / "fast_scenario.toml").write_text(
            tomli_w.dumps(_fast_scenario()))
    notes.append(f"{kind} file: {case.describe()}")
    return str(path), case


def _out_arg(ws: Workspace, ch: Any, notes: list[str], bad_only: bool = False) -> str:
    opts = ["file", "under_file", "unwritable"]
    if not bad_only:  # an empty --out (the working directory) is valid, but not cheap
        opts = ["normal"] * 6 + ["dotdot", "empty"] + opts
    what = ch.choice(opts)
    if what == "normal":
        return str(ws.out)
    notes.append(f"--out {what}")
    if what == "dotdot":
        return str(ws.cwd / "sub" / ".." / "out2")
    if what == "file":
        return str(ws.inp / "afile")
    if what == "under_file":
        return str(ws.inp / "afile" / "sub")
    if what == "unwritable":
        if os.geteuid() != 0:
            ro = ws.inp / "readonly"
            ro.mkdir(exist_ok=True)
            ro.chmod(0o555)
            return str(ro / "out")
        return "/proc/sailnav-fuzz/out"
    return ""


def _mutate_args(args: list[tuple[str, list[str]]], ch: Any, notes: list[str],
                 n_min: int = 0) -> list[str]:
    """Replace, drop or duplicate values of ``(flag, values)`` pairs; add unknown flags."""
    args = [(f, list(v)) for f, v in args]
    n = ch.integer(n_min, 2)
    extra: list[str] = []
    for _ in range(n):
        op = ch.choice(("value", "value", "value", "missing", "unknown", "repeat"))
        if op == "unknown" or not args:
            u = ch.choice(UNKNOWN)
            notes.append(f"extra argument {u}")
            extra.append(u)
            continue
        i = ch.integer(0, len(args) - 1)
        flag, vals = args[i]
        if op == "value" and vals:
            j = ch.integer(0, len(vals) - 1)
            vals[j] = ch.choice(BAD_NUMBERS)
            notes.append(f"{flag} {vals[j]!r}")
        elif op == "missing" or not vals:
            args[i] = (flag, [])
            if not vals:
                extra.append(flag)
            notes.append(f"{flag} without value")
            args.append(args.pop(i))  # at the end, so that the value is really missing
        else:
            args.append((flag, list(vals)))
            notes.append(f"{flag} twice")
    flat: list[str] = []
    for f, v in args:
        flat += [f, *v]
    return flat + extra


def make_cli_case(command: str, ch: Any, ws: Workspace, cheap: bool = False) -> CliCase:
    """A mutated invocation of ``command`` (its files written into ``ws``).

    With ``cheap`` (the default test profile), ``analyze``, whose valid run takes about
    ten seconds, always gets at least one bad argument, and ``run`` keeps the scenario's
    line-of-sight controller (an NMPC build takes seconds).
    """
    notes: list[str] = []
    fcase = None
    if command == "demo":
        what = ch.choice(("out", "args"))
        if what == "out":
            argv = ["demo", "--quiet", "--out", _out_arg(ws, ch, notes, bad_only=True)]
        else:
            argv = ["demo", *_mutate_args([("--out", [str(ws.out)])], ch, notes, 1)]
            argv.append(ch.choice(("--bogus", "--quiet=yes", "--no-such-flag")))
            notes.append("bad argument")
        return CliCase(command, argv, notes)
    if command == "scenarios":
        what = ch.choice(("list", "copy", "copy", "copy"))
        if what == "list":
            argv = ["scenarios", *ch.choice(([], ["list"], ["list", "extra"], ["--bogus"]))]
            return CliCase(command, argv, notes + [f"list {argv[1:]}"])
        name = ch.choice(("triangle", "comparison_200", "nope", "../triangle", "a/b", "",
                          "triangle.toml"))
        dest = ch.choice((str(ws.out / "copy"), str(ws.out / "copy" / "x.toml"), None, "",
                          str(ws.inp / "studies" / "scenario.toml"), str(ws.out)))
        notes.append(f"copy {name!r} to {dest!r}")
        argv = ["scenarios", "copy", name, *([] if dest is None else [dest])]
        if ch.choice((False, True)):
            argv.append(ch.choice(("--overwrite", "--bogus")))
        return CliCase(command, argv, notes)
    if command == "report":
        folder = ch.choice((str(ws.inp), str(ws.inp / "missing"), "",
                            str(ws.inp / "studies" / "scenario.toml"), str(ws.out)))
        notes.append(f"STUDY_DIR {folder!r}")
        argv = ["report", folder]
        if ch.choice((False, True)):
            argv += ["--out", _out_arg(ws, ch, notes)]
        if ch.choice((False, True)):
            argv.append(ch.choice(("--no-figures", "--bogus")))
        return CliCase(command, argv, notes)
    if command == "reproduce":
        seeds = ch.choice(("-1", "0", "-0", str(2**64), "nan", "abc", "1e300", ""))
        notes.append(f"--seeds {seeds!r}")
        out = _out_arg(ws, ch, notes)
        argv = ["reproduce", "--no-jit", "--out", out, "--seeds", seeds]
        if ch.choice((False, True)):
            argv.append(ch.choice(UNKNOWN[:3]))
        return CliCase(command, argv, notes)
    if command == "run":
        sc = _fast_scenario()
        name = ch.choice(("tiny", "tiny", "tiny", "../../escape/evil",
                          str(ws.root / "abs" / "evil"), "a/b", "..", ""))
        if name != "tiny":
            notes.append(f"scenario name {name!r}")
        sc["name"] = name
        valid = ws.inp / "studies" / "scenario.toml"
        valid.write_text(tomli_w.dumps(sc))
        bases = [("fast_scenario.toml", sc)]
        path, fcase = _file_arg(ws, ch, "scenario", valid, notes, bases)
        args = [("--out", [_out_arg(ws, ch, notes)])]
        if ch.choice((False, True)):
            args.append(("--seed", [ch.choice(("0", "1", "12345"))]))
        if ch.choice((False, False, True)):
            kinds = ("los", "pid") if cheap else ("los", "aware", "baseline", "pid")
            args.append(("--controller", [ch.choice(kinds)]))
        argv = ["run", path, "--quiet", "--no-jit", *_mutate_args(args, ch, notes)]
        return CliCase(command, argv, notes, fcase)
    if command == "study":
        st = _fast_study()
        valid = ws.inp / "studies" / "study.toml"
        valid.write_text(tomli_w.dumps(st))
        path, fcase = _file_arg(ws, ch, "study", valid, notes, [("fast_study.toml", st)])
        args = [("--out", [_out_arg(ws, ch, notes)]), ("--workers", ["0"])]
        if ch.choice((False, True)):
            args.append(("--seeds", ["1"]))
        if ch.choice((False, False, False, True)):
            sch = ch.choice(("tcp://127.0.0.1:1", "bogus://x", "tcp://127.0.0.1:99999",
                             "tcp://[::1", ""))
            args.append(("--scheduler", [sch]))
            notes.append(f"--scheduler {sch!r}")
        argv = ["study", path, "--no-progress", "--no-figures",
                *_mutate_args(args, ch, notes)]
        return CliCase(command, argv, notes, fcase)
    if command in ("simulate", "polar", "analyze"):
        boat = ws.inp / "studies" / "boat.toml"
        boat.write_text(tomli_w.dumps(_read(Path(__file__).resolve().parents[2] / "src"
                                            / "sailnav" / "model" / "data"
                                            / "xiao_jouffroy_12m.toml")))
        args: list[tuple[str, list[str]]] = []
        if ch.choice((False, True)):
            bpath, fcase = _file_arg(ws, ch, "boat", boat, notes)
            args.append(("--boat", [bpath]))
        if command == "simulate":
            args += [("--duration", [ch.choice(("1", "0.5", "2"))]),
                     ("--out", [_out_arg(ws, ch, notes)])]
            for flag, v in (("--wind-speed", "4"), ("--wind-from", "0"), ("--heading", "-90"),
                            ("--start-heading", "90"), ("--start-speed", "3"),
                            ("--sheet", "30"), ("--dt", "0.05"), ("--dt-control", "0.2")):
                if ch.choice((False, True)):
                    args.append((flag, [v]))
        elif command == "polar":
            tws = ["4"] if ch.choice((True, False)) else ["3", "6"]
            args += [("--tws", tws), ("--out", [_out_arg(ws, ch, notes)])]
        else:
            which = ch.choice(("output", "latex", "none"))
            target = ch.choice(("normal", "file_dir", "under_file", "missing_dir"))
            dest = {"normal": ws.out / "report.md", "file_dir": ws.inp / "adir.toml",
                    "under_file": ws.inp / "afile" / "r.md",
                    "missing_dir": ws.out / "no" / "such" / "r.md"}[target]
            if target != "normal" and which != "none":
                notes.append(f"{which} path {target}")
            if which == "output":
                args.append(("--output", [str(dest)]))
            elif which == "latex":
                args += [("--output", [str(ws.out / "r.md")]), ("--latex", [str(dest)])]
            for flag, v in (("--speed-range", ["0", "4"]), ("--eps-v", ["0.05"]),
                            ("--eps-r", ["0.02"]), ("--kappa-scale", ["1000"]),
                            ("--seed", ["0"])):
                if ch.choice((False, True)):
                    args.append((flag, v))
        if command == "analyze" and cheap and not notes:  # one surely bad number
            flag = ch.choice(("--eps-v", "--eps-r", "--kappa-scale", "--seed"))
            val = ch.choice(("-1", "nan", "inf", "-inf", "abc", "", str(2**64)))
            args = [a for a in args if a[0] != flag] + [(flag, [val])]
            notes.append(f"{flag} {val!r}")
        argv = [command, *_mutate_args(args, ch, notes)]
        return CliCase(command, argv, notes, fcase)
    if command == "plan":
        args = [("--out", [_out_arg(ws, ch, notes)])]
        if ch.choice((True, True, False)):
            args.append(("--reference", [ch.choice(("1", "2"))]))
            pos: list[str] = []
        else:
            pl = copy.deepcopy(PLANNER_BASE)
            valid = ws.inp / "studies" / "planner.toml"
            valid.write_text(tomli_w.dumps(pl))
            p, fcase = _file_arg(ws, ch, "planner", valid, notes,
                                 [("planner.toml", copy.deepcopy(PLANNER_BASE))])
            pos = [p]
        for flag, v in (("--sigma", ["0.1"]), ("--drift", ["0.01"]), ("--mc", ["20"]),
                        ("--start", ["1.5", "0", "1"]), ("--dt", ["0.05"]), ("--seed", ["1"])):
            if ch.choice((False, False, True)):
                args.append((flag, v))
        if ch.choice((False, False, False, True)):  # the deadline objective and its flags
            args += [("--objective", ["deadline"]), ("--deadline", ["20"])]
            for flag, v in (("--horizon", ["25"]), ("--store-every", ["5"])):
                if ch.choice((False, True)):
                    args.append((flag, v))
        argv = ["plan", *pos, *_mutate_args(args, ch, notes)]
        if ch.choice((True, True, True, False)):
            argv.append("--no-figures")
        return CliCase(command, argv, notes, fcase)
    raise KeyError(command)
