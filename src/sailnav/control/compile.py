"""Compiled NLP solvers, cached on disk.

The NLP's functions (cost, constraints, their derivatives) are generated as C code by
CasADi from the MX graph (the shooting-stage function and its derivatives appear once as C
functions instead of N inlined copies: a smaller file and a much faster build), compiled
once with the system C compiler into a shared library named by a hash of the generated
source, and loaded by ``casadi.nlpsol`` from that library. A second process (or a later run)
with the same problem finds the library and skips the build (15-40 s). Without a working
compiler, or when the build fails, the interpreted (SX-expanded) solver is used instead.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca

__all__ = ["cache_dir", "compiled_function", "compiled_library", "compiled_nlpsol",
           "compiled_per_model", "find_compiler", "sweep_stale_build_folders"]


def cache_dir() -> Path:
    """Folder of compiled solvers: ``$SAILNAV_CACHE/casadi`` or ``~/.cache/sailnav/casadi``."""
    root = os.environ.get("SAILNAV_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "sailnav"
    path = base / "casadi"
    path.mkdir(parents=True, exist_ok=True)
    return path


def find_compiler() -> str | None:
    """The C compiler to use (``$CC``, ``gcc``, ``cc`` or ``clang``), or ``None``."""
    for cand in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cand and shutil.which(cand):
            return cand
    return None


_TMP_PREFIX = "sailnav-cg-"


def sweep_stale_build_folders(root: str | Path | None = None) -> list[Path]:
    """Remove code-generation folders left by dead processes (``sailnav-cg-<pid>-*``).

    A process killed outright (SIGKILL) cannot remove its own temporary folder; the next
    build removes it. Folders of running processes are left alone.
    """
    from sailnav.io.atomic import pid_alive

    root = Path(root or tempfile.gettempdir())
    removed = []
    for p in root.glob(f"{_TMP_PREFIX}*"):
        pid = p.name[len(_TMP_PREFIX):].split("-", 1)[0]
        if p.is_dir() and pid.isdigit() and not pid_alive(int(pid)):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def _build(name: str, generate: object, salt: bytes, flags: tuple[str, ...]
           ) -> tuple[Path | None, str]:
    """Generate C code with ``generate(filename)`` and compile it into the cache.

    The code is generated in a temporary folder (``sailnav-cg-<pid>-*``, removed on return,
    on an exception and, through :func:`sailnav.signals.terminate_as_interrupt`, on SIGTERM); a
    library with the same hash already in the cache is returned without compiling.
    """
    cc = find_compiler()
    if cc is None:
        return None, "interpreted: no C compiler found"
    sweep_stale_build_folders()
    with tempfile.TemporaryDirectory(prefix=f"{_TMP_PREFIX}{os.getpid()}-") as tmp:
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            generate(f"{name}.c")
        finally:
            os.chdir(cwd)
        src = Path(tmp) / f"{name}.c"
        code = src.read_bytes()
        key = hashlib.sha256(code + salt + " ".join(flags).encode()).hexdigest()[:16]
        lib = cache_dir() / f"{name}_{key}.so"
        if lib.exists():
            return lib, "compiled (cached)"
        out = Path(tmp) / "lib.so"
        try:
            subprocess.run([cc, *flags, "-fPIC", "-shared", str(src), "-o", str(out), "-lm"],
                           check=True, capture_output=True, timeout=900)
        except (subprocess.SubprocessError, OSError) as exc:
            return None, f"interpreted: compilation failed ({exc})"
        # Atomic publication: concurrent builders of the same problem never see a partial file.
        tmp_lib = lib.with_suffix(f".{os.getpid()}.tmp")
        try:
            shutil.copyfile(out, tmp_lib)
            os.replace(tmp_lib, lib)
        finally:
            tmp_lib.unlink(missing_ok=True)
    return lib, "compiled"


def compiled_function(fn: ca.Function, flags: tuple[str, ...] = ("-O2",)
                      ) -> tuple[ca.Function, str]:
    """A CasADi function as compiled code (cached like the NLPs), or itself as fallback.

    Returns
    -------
    function, mode
        The loaded external function (or ``fn``) and the mode string.
    """
    lib, mode = _build(fn.name(), lambda fname: fn.generate(fname), b"function", flags)
    if lib is None:
        return fn, mode
    try:
        return ca.external(fn.name(), str(lib)), mode
    except RuntimeError as exc:
        return fn, f"interpreted: loading the compiled library failed ({exc})"


_PER_MODEL: dict[tuple[Any, ...], tuple[object, ca.Function, str]] = {}


def compiled_per_model(model: object, key: tuple[Any, ...], build: Callable[[], ca.Function],
                       compiled: bool = True) -> tuple[ca.Function, str]:
    """``build()`` as compiled code, built once per model object and ``key`` in a process.

    For the functions of a model that every run of a process uses (the env's plant
    interval, the EKF's prediction): the first call builds and compiles
    (:func:`compiled_function`), later calls with the same model object and key return the
    same function. ``compiled=False`` keeps ``build()`` interpreted.

    Returns
    -------
    function, mode
        As :func:`compiled_function` (``"interpreted: not compiled"`` without compiling).
    """
    full = (id(model), *key, compiled)
    hit = _PER_MODEL.get(full)
    if hit is not None and hit[0] is model:
        return hit[1], hit[2]
    fn, mode = build(), "interpreted: not compiled"
    if compiled:
        fn, mode = compiled_function(fn)
    _PER_MODEL[full] = (model, fn, mode)
    return fn, mode


def compiled_library(name: str, plugin: str, nlp: dict, opts: dict,
                     flags: tuple[str, ...] = ("-O2",)) -> tuple[Path | None, str]:
    """Generate, compile (or find in the cache) the shared library of an NLP's functions.

    Parameters
    ----------
    name, plugin, nlp, opts
        As for ``casadi.nlpsol`` (the plugin decides which derivative functions exist).
    flags
        Compiler flags.

    Returns
    -------
    library, mode
        The library path (``None`` when none could be built) and ``"compiled (cached)"``,
        ``"compiled"`` or ``"interpreted: <why>"``.
    """
    graph = ca.nlpsol(name, plugin, nlp, opts)
    return _build(f"{name}_nlp", graph.generate_dependencies, plugin.encode(), flags)


def compiled_nlpsol(name: str, plugin: str, nlp: dict, opts: dict,
                    flags: tuple[str, ...] = ("-O2",),
                    library: Path | None = None) -> tuple[ca.Function, str]:
    """An ``nlpsol`` whose NLP functions run as compiled code (or the interpreted fallback).

    Parameters
    ----------
    name, plugin, nlp, opts
        As for ``casadi.nlpsol``.
    flags
        Compiler flags.
    library
        A library from :func:`compiled_library` for this NLP (skips the code generation).

    Returns
    -------
    solver, mode
        The solver and ``"compiled (cached)"``, ``"compiled"`` or ``"interpreted: <why>"``.
    """
    mode = "compiled (cached)"
    if library is None:
        library, mode = compiled_library(name, plugin, nlp, opts, flags)
    if library is not None:
        try:
            return ca.nlpsol(name, plugin, str(library), opts), mode
        except RuntimeError as exc:
            mode = f"interpreted: loading the compiled library failed ({exc})"
    return ca.nlpsol(name, plugin, nlp, {**opts, "expand": True}), mode
