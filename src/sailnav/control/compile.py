"""Compiled NLP solvers, cached on disk.

The NLP's functions (cost, constraints, their derivatives) are generated as C code by
CasADi, compiled once with the system C compiler into a shared library named by a hash of
the generated source, and loaded by ``casadi.nlpsol`` from that library. A second process
(or a later run) with the same problem finds the library and skips the 15-30 s build.
Without a working compiler the interpreted (SX-expanded) solver is used instead.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

__all__ = ["cache_dir", "compiled_nlpsol", "find_compiler"]


def cache_dir() -> Path:
    """Folder of compiled solvers: ``$SAILNAV_CACHE`` or ``~/.cache/sailnav/casadi``."""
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


def compiled_nlpsol(name: str, plugin: str, nlp: dict, opts: dict,
                    flags: tuple[str, ...] = ("-O2",)) -> tuple[ca.Function, str]:
    """An ``nlpsol`` whose NLP functions run as compiled code.

    Parameters
    ----------
    name, plugin, nlp, opts
        As for ``casadi.nlpsol``.
    flags
        Compiler flags.

    Returns
    -------
    solver, mode
        The solver and ``"compiled (cached)"``, ``"compiled"`` or ``"interpreted: <why>"``.
    """
    interp_opts = {**opts, "expand": True}
    cc = find_compiler()
    if cc is None:
        return ca.nlpsol(name, plugin, nlp, interp_opts), "interpreted: no C compiler found"
    base = ca.nlpsol(name, plugin, nlp, interp_opts)
    # Generate from the MX graph: the shooting-stage function and its derivatives appear
    # once as C functions instead of N inlined copies (smaller code, much faster build).
    graph = ca.nlpsol(name, plugin, nlp, opts)
    with tempfile.TemporaryDirectory(prefix="sailnav-cg-") as tmp:
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            graph.generate_dependencies(f"{name}_nlp.c")
        finally:
            os.chdir(cwd)
        src = Path(tmp) / f"{name}_nlp.c"
        code = src.read_bytes()
        key = hashlib.sha256(code + plugin.encode() + " ".join(flags).encode()).hexdigest()[:16]
        lib = cache_dir() / f"{name}_{key}.so"
        mode = "compiled (cached)"
        if not lib.exists():
            mode = "compiled"
            out = Path(tmp) / "lib.so"
            try:
                subprocess.run([cc, *flags, "-fPIC", "-shared", str(src), "-o", str(out), "-lm"],
                               check=True, capture_output=True, timeout=600)
            except (subprocess.SubprocessError, OSError) as exc:
                return base, f"interpreted: compilation failed ({exc})"
            tmp_lib = lib.with_suffix(f".{os.getpid()}.tmp")
            shutil.copyfile(out, tmp_lib)
            os.replace(tmp_lib, lib)
    try:
        return ca.nlpsol(name, plugin, str(lib), opts), mode
    except RuntimeError as exc:
        return base, f"interpreted: loading the compiled library failed ({exc})"
