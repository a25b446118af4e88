#!/usr/bin/env python3
"""Bootstrap the local environment and run sailnav or its test suite.

Usage::

    python3 dev.py demo            # the main job (``sailnav demo``)
    python3 dev.py test [ARGS...]  # ruff + pytest (ARGS go to pytest)
    python3 dev.py sailnav ARGS... # any sailnav command
    python3 dev.py bench NAME      # run benchmarks/NAME.py

The first call creates ``.venv`` next to this file and installs the pinned
dependencies of ``requirements.lock`` plus the package itself (editable).
Later calls reuse it; it is rebuilt when the lock file or pyproject changes.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
STAMP = VENV / ".sailnav-stamp"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")


def _fingerprint() -> str:
    h = hashlib.sha256()
    for name in ("requirements.lock", "pyproject.toml"):
        h.update((ROOT / name).read_bytes())
    return h.hexdigest()


def ensure_env() -> None:
    """Create or refresh the virtual environment when the pins changed."""
    want = _fingerprint()
    if STAMP.exists() and STAMP.read_text().strip() == want:
        return
    if not (BIN / "python").exists():
        print(f"[dev] creating virtual environment in {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    py = str(BIN / "python")
    pip = [py, "-m", "pip", "--disable-pip-version-check", "-q"]
    print("[dev] installing pinned dependencies (requirements.lock)", flush=True)
    subprocess.check_call([*pip, "install", "-r", str(ROOT / "requirements.lock")])
    subprocess.check_call([*pip, "install", "--no-deps", "--no-build-isolation", "-e", str(ROOT)])
    STAMP.write_text(want + "\n")


def main(argv: list[str]) -> int:
    if not argv or argv[0] in {"-h", "--help"}:
        print(__doc__)
        return 0
    ensure_env()
    cmd, rest = argv[0], argv[1:]
    env = dict(os.environ)
    env.setdefault("MPLBACKEND", "Agg")
    if cmd == "test":
        rc = subprocess.call([str(BIN / "ruff"), "check", "src", "tests", "benchmarks", "dev.py"],
                             cwd=ROOT, env=env)
        if rc != 0:
            return rc
        return subprocess.call([str(BIN / "python"), "-m", "pytest", *rest], cwd=ROOT, env=env)
    if cmd == "bench":
        return subprocess.call([str(BIN / "python"), str(ROOT / "benchmarks" / f"{rest[0]}.py"),
                                *rest[1:]], cwd=ROOT, env=env)
    if cmd == "sailnav":
        return subprocess.call([str(BIN / "sailnav"), *rest], env=env)
    return subprocess.call([str(BIN / "sailnav"), cmd, *rest], env=env)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
