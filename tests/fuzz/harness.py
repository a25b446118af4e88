"""Run a loader or a CLI call on one input and classify the outcome.

Outcome categories (``Outcome.category``):

``ok``
    loaded into an object whose floats are all finite / the command exited with a
    documented code;
``rejected``
    a :class:`~sailnav.errors.ConfigError` naming the file (and the mutated key);
``traceback``
    any other exception (or, for the CLI, exit code 70 ``INTERNAL`` or an undocumented one);
``garbage``
    loaded, but a float of the object is NaN or infinite;
``no-file``, ``no-key``
    a ``ConfigError`` whose message does not name the file, or the mutated key;
``hang``
    over the time limit;
``escape``
    the command created a file outside its ``--out`` folder.
"""

from __future__ import annotations

import json
import math
import os
import resource
import select
import signal
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sailnav.errors import ConfigError

__all__ = [
    "DOCUMENTED_EXIT",
    "FAILURES",
    "LOADERS",
    "Outcome",
    "check_loader",
    "floats_finite",
    "run_cli",
    "warm_imports",
]

FAILURES = ("traceback", "garbage", "no-file", "no-key", "hang", "escape")
"""Categories that break a property."""


@dataclass
class Outcome:
    """The classified result of one input."""

    category: str
    detail: str = ""
    seconds: float = 0.0

    @property
    def failed(self) -> bool:
        """Whether the outcome breaks the property."""
        return self.category in FAILURES


def _load_scenario(p: Path) -> Any:
    from sailnav.study.scenario import load_scenario

    return load_scenario(p)


def _load_boat(p: Path) -> Any:
    from sailnav.model.params import load_boat

    return load_boat(p)


def _load_study(p: Path) -> Any:
    from sailnav.study.spec import load_study

    return load_study(p)


def _load_planner(p: Path) -> Any:
    from sailnav.planner.problem import PlannerProblem

    return PlannerProblem.from_toml(p)


def _load_polar(p: Path) -> Any:
    from sailnav.model.polar import Polar

    return Polar.read_pol(p)


LOADERS: dict[str, Callable[[Path], Any]] = {
    "scenario": _load_scenario, "boat": _load_boat, "study": _load_study,
    "planner": _load_planner, "polar": _load_polar,
}
"""The loader of each kind: ``load_scenario``, ``load_boat``, ``load_study``,
``PlannerProblem.from_toml`` and ``Polar.read_pol``."""


def _nonfinite(obj: Any, where: str = "") -> list[str]:
    bad: list[str] = []
    if isinstance(obj, float):
        if not math.isfinite(obj):
            bad.append(f"{where}={obj}")
    elif isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" and not np.all(np.isfinite(obj)):
            bad.append(f"{where}=array with non-finite")
    elif isinstance(obj, dict):
        for k, v in obj.items():
            bad.extend(_nonfinite(v, f"{where}.{k}" if where else str(k)))
    elif isinstance(obj, list | tuple):
        for i, v in enumerate(obj):
            bad.extend(_nonfinite(v, f"{where}.{i}"))
    return bad


def floats_finite(obj: Any) -> list[str]:
    """Keys of non-finite floats in a loaded object (pydantic model, study, polar)."""
    from pydantic import BaseModel

    if isinstance(obj, BaseModel):
        return _nonfinite(obj.model_dump())
    if hasattr(obj, "cells") and hasattr(obj, "spec"):  # a Study
        bad = _nonfinite(obj.spec.model_dump(), "study")
        for c in obj.cells:
            bad.extend(_nonfinite(c.scenario.model_dump(), c.scenario_name))
        return bad
    if hasattr(obj, "twa_deg"):  # a Polar
        return _nonfinite({"twa_deg": obj.twa_deg, "tws": obj.tws, "speed": obj.speed})
    return _nonfinite(obj)


class _Timeout(BaseException):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise _Timeout


def check_loader(kind: str, case: Any, path: Path, limit: float = 10.0) -> Outcome:
    """Load ``path`` (written from ``case``) with the loader of ``kind`` and classify it.

    Parameters
    ----------
    kind
        One of :data:`LOADERS`.
    case
        The :class:`~strategies.Case` (its ``key`` must be named for document mutations).
    path
        The file written from it.
    limit
        Seconds before the load counts as a hang.
    """
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, limit)
    t0 = time.perf_counter()
    try:
        obj = LOADERS[kind](path)
    except _Timeout:
        return Outcome("hang", f"over {limit} s", limit)
    except ConfigError as exc:
        msg = str(exc)
        dt = time.perf_counter() - t0
        if str(path) not in msg:
            return Outcome("no-file", f"ConfigError without the file: {msg[:300]}", dt)
        key = case.key
        names = [str(p) for p in (case.path or ()) if isinstance(p, str)]
        if case.op in ("replace", "raw", "drop", "add", "table") and key \
                and not any(n in msg for n in names):
            return Outcome("no-key", f"ConfigError without key {key!r}: {msg[:300]}", dt)
        return Outcome("rejected", msg.split("\n")[0][:200], dt)
    except Exception as exc:  # noqa: BLE001 - the point: anything else is a defect
        tb = traceback.extract_tb(exc.__traceback__)
        frames = [f for f in tb if "sailnav" in f.filename] or tb
        at = f"{Path(frames[-1].filename).name}:{frames[-1].lineno} {frames[-1].name}"
        return Outcome("traceback", f"{type(exc).__name__}: {str(exc)[:200]} (at {at})",
                       time.perf_counter() - t0)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    dt = time.perf_counter() - t0
    bad = floats_finite(obj)
    if bad:
        return Outcome("garbage", "loaded with non-finite " + ", ".join(bad[:5]), dt)
    return Outcome("ok", "", dt)


# ----------------------------------------------------------------------------------- CLI

DOCUMENTED_EXIT = frozenset({0, 1, 2, 3, 4, 130})
"""Exit codes a fuzzed call may end with (``ExitCode`` without ``INTERNAL``; argparse: 2)."""


def _snapshot(root: Path) -> set[str]:
    out = set()
    for dirpath, dirnames, filenames in os.walk(root):
        for n in filenames + dirnames:
            out.add(os.path.join(dirpath, n))
    return out


def _child(argv: list[str], cwd: Path, wfd: int, mem_bytes: int | None) -> None:
    """Body of the forked child: run ``sailnav.cli.main(argv)``, report through ``wfd``."""
    report: dict[str, Any]
    try:
        os.chdir(cwd)
        fd = os.open(cwd / "console.log", os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.environ["MPLBACKEND"] = "Agg"
        if mem_bytes:
            resource.setrlimit(resource.RLIMIT_AS, (mem_bytes, mem_bytes))
        from sailnav.cli import main

        try:
            code = main(list(argv))
            report = {"kind": "return", "code": code if isinstance(code, int) else repr(code)}
        except SystemExit as exc:
            c = exc.code
            report = {"kind": "exit", "code": c if isinstance(c, int) or c is None
                      else repr(c)}
    except BaseException as exc:  # noqa: BLE001
        tb = traceback.extract_tb(exc.__traceback__)
        frames = [f for f in tb if "sailnav" in f.filename and "cli.py" not in f.filename] \
            or [f for f in tb if "sailnav" in f.filename] or tb
        at = f"{Path(frames[-1].filename).name}:{frames[-1].lineno} {frames[-1].name}"
        report = {"kind": "exception", "type": type(exc).__name__,
                  "message": str(exc)[:300], "at": at}
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        os.write(wfd, json.dumps(report).encode())
    finally:
        os._exit(0)


def warm_imports() -> None:
    """Import what the commands use, once, so that every forked call starts warm.

    Only imports in this process: no computation (no Numba thread pool) is started before
    the forks. The planner's Numba kernels are compiled into their on-disk cache by a
    separate process first: on a clean checkout the first forked ``sailnav run`` would
    otherwise spend most of its time limit compiling them.
    """
    import subprocess
    import sys

    subprocess.run([sys.executable, "-c",
                    "from sailnav.planner.solver import compile_kernels; compile_kernels()"],
                   check=False, timeout=600, capture_output=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401

    import sailnav.analysis.cli  # noqa: F401
    import sailnav.cli  # noqa: F401
    import sailnav.model.vpp  # noqa: F401
    import sailnav.planner.cli  # noqa: F401
    import sailnav.sim.simulate  # noqa: F401
    import sailnav.study.cli  # noqa: F401
    import sailnav.study.commands  # noqa: F401
    import sailnav.study.study  # noqa: F401


def _vm_size() -> int:
    try:
        with open("/proc/self/status") as fh:
            for ln in fh:
                if ln.startswith("VmSize:"):
                    return int(ln.split()[1]) * 1024
    except OSError:
        pass
    return 0


def run_cli(argv: list[str], root: Path, cwd: Path, out: list[Path] | None, limit: float = 20.0,
            mem_extra: float = 2.5e9) -> Outcome:
    """Run ``sailnav.cli.main(argv)`` in a forked child and classify the outcome.

    Parameters
    ----------
    argv
        The arguments (after ``sailnav``).
    root
        Folder that must contain every file the call creates (snapshotted before).
    cwd
        Working directory of the call (inside ``root``).
    out
        The folders the call may write into (``--out``): a file created under ``root`` but
        outside them (and other than the console log) counts as an escape. ``None``: no
        check.
    limit
        Wall-clock seconds; the child is killed after it and the call counts as a hang.
    mem_extra
        Address space the child may allocate beyond the parent's (bytes): a call that
        allocates without bound then ends in a MemoryError instead of swapping.
    """
    before = _snapshot(root)
    rfd, wfd = os.pipe()
    mem = _vm_size() + int(mem_extra) if mem_extra else None
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - child
        os.close(rfd)
        os.setpgid(0, 0)
        _child(argv, cwd, wfd, mem)
    os.close(wfd)
    chunks = []
    hung = False
    deadline = t0 + limit
    while True:
        left = deadline - time.perf_counter()
        if left <= 0:
            hung = True
            break
        r, _, _ = select.select([rfd], [], [], left)
        if r:
            b = os.read(rfd, 65536)
            if not b:
                break
            chunks.append(b)
    if hung:
        for sig in (signal.SIGKILL,):
            try:
                os.killpg(pid, sig)
            except ProcessLookupError:
                pass
    _, status = os.waitpid(pid, 0)
    os.close(rfd)
    dt = time.perf_counter() - t0
    log = cwd / "console.log"
    tail = log.read_text(errors="replace")[-300:] if log.exists() else ""
    if hung:
        return Outcome("hang", f"over {limit:.0f} s", dt)
    try:
        rep = json.loads(b"".join(chunks) or b"{}")
    except ValueError:
        rep = {}
    if not rep:
        return Outcome("traceback", f"child died (status {status}): {tail}", dt)
    if rep["kind"] == "exception":
        return Outcome("traceback", f"{rep['type']}: {rep['message'][:200]} (at {rep['at']})",
                       dt)
    code = rep["code"]
    code = 0 if code is None else code
    if not isinstance(code, int) or code not in DOCUMENTED_EXIT:
        return Outcome("traceback", f"exit code {code!r}: {tail[-200:]}", dt)
    if out is not None:
        allowed = tuple(os.path.normpath(str(o)) + os.sep for o in out)
        new = [p for p in _snapshot(root) - before
               if not (os.path.normpath(p) + os.sep).startswith(allowed) and p != str(log)]
        if new:
            return Outcome("escape", f"created outside --out: {sorted(new)[:3]}", dt)
    if code == 0:
        junk = _garbage_outputs(root, before, tail)
        if junk:
            return Outcome("garbage", junk, dt)
    return Outcome("ok" if code == 0 else "rejected", f"exit {code}", dt)


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def _garbage_outputs(root: Path, before: set[str], console: str) -> str:
    """Why a call that exited 0 still produced garbage ('' if it did not): a JSON output
    holding ``NaN``/``Infinity`` (not JSON), a ``.pol`` that does not read back finite, or
    a run reported non-finite."""
    for p in sorted(_snapshot(root) - before):
        if p.endswith(".pol") and os.path.isfile(p):
            from sailnav.model.polar import Polar

            try:
                bad = floats_finite(Polar.read_pol(p))
            except ConfigError as exc:
                bad = [str(exc)[:120]]
            if bad:
                return f"exit 0 but {Path(p).name}: {', '.join(bad[:3])}"
        if p.endswith(".json") and os.path.isfile(p):
            try:
                json.loads(Path(p).read_text(), parse_constant=_no_constant)
            except ValueError as exc:
                return f"exit 0 but {Path(p).name}: {exc}"
    if "nonfinite" in console or "non-finite" in console:
        return f"exit 0 but the run went non-finite: {console[-160:]}"
    return ""
