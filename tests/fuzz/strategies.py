"""Mutated input files for the loaders, generated from the shipped (valid) files.

Every generator takes a *chooser*: :class:`DrawChooser` wraps a hypothesis ``draw`` (the
property tests, which shrink), :class:`RandomChooser` a seeded ``random.Random`` (the
benchmark's collecting mode, which classifies every outcome instead of stopping at the
first failure). Both drive the same mutation functions, so the two modes try the same
kinds of input.

A :class:`Case` is one input: a mutated document (written with ``tomli_w``), or raw bytes
(syntax mutations, binary, truncated, invalid UTF-8), or a directory in place of the file.
"""

from __future__ import annotations

import copy
import math
import random
import shutil
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w
from hypothesis import strategies as st

__all__ = [
    "KINDS",
    "Case",
    "DrawChooser",
    "RandomChooser",
    "ROOT",
    "base_documents",
    "cases",
    "make_case",
    "write_case",
]

ROOT = Path(__file__).resolve().parents[2]
"""The repository (shipped scenarios, studies and data files)."""

KINDS = ("scenario", "boat", "study", "planner", "polar")
"""The loaders under test."""

_DATA = ROOT / "src" / "sailnav" / "model" / "data"
_SCENARIOS = ROOT / "src" / "sailnav" / "data" / "scenarios"
_STUDIES = ROOT / "src" / "sailnav" / "data" / "studies"
_TESTDATA = ROOT / "tests" / "data"

# ------------------------------------------------------------------------------- choosers


class RandomChooser:
    """Choices from a seeded ``random.Random`` (collecting mode)."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)

    def choice(self, seq: list | tuple) -> Any:
        return seq[self.rng.randrange(len(seq))]

    def integer(self, lo: int, hi: int) -> int:
        return self.rng.randint(lo, hi)

    def binary(self, lo: int, hi: int) -> bytes:
        return bytes(self.rng.randrange(256) for _ in range(self.rng.randint(lo, hi)))


class DrawChooser:
    """Choices from a hypothesis ``draw`` (property tests; shrinks towards early entries)."""

    def __init__(self, draw: Any) -> None:
        self.draw = draw

    def choice(self, seq: list | tuple) -> Any:
        return self.draw(st.sampled_from(list(seq)))

    def integer(self, lo: int, hi: int) -> int:
        return self.draw(st.integers(lo, hi))

    def binary(self, lo: int, hi: int) -> bytes:
        return self.draw(st.binary(min_size=lo, max_size=hi))


# ------------------------------------------------------------------------------- the bases


def _read(path: Path) -> dict[str, Any]:
    with path.open("rb") as fh:
        return tomllib.load(fh)


PLANNER_BASE: dict[str, Any] = {
    "planner": {
        "target_radius": 2.0, "r_max": 20.0, "tack_time": 5.0, "drift": 0.0,
        "volatility": 0.05,
        "polar": {"source": "sun_odyssey_40_8kn", "wind_speed": 4.0},
        "grid": {"dr": 0.5, "dtheta": 0.05},
        "solver": {"max_sweeps": 50},
    }
}


def _resolved(kind: str) -> tuple[str, dict[str, Any]]:
    """A shipped file with every default written out, so that optional keys get mutated too."""
    if kind == "scenario":
        from sailnav.study.scenario import load_scenario

        return "tiny_resolved.toml", load_scenario(_TESTDATA / "tiny_scenario.toml").resolved()
    if kind == "study":
        from sailnav.study.spec import validate_study_mapping

        spec = validate_study_mapping(_read(_TESTDATA / "tiny_study.toml"), "tiny_study")
        return "tiny_study_resolved.toml", spec.model_dump(mode="json", exclude_none=True)
    from sailnav.planner.problem import PlannerProblem

    pp = PlannerProblem.from_mapping(PLANNER_BASE["planner"])
    return "planner_resolved.toml", {"planner": pp.model_dump(mode="json", exclude_none=True)}
"""A small valid planner file (the ``[planner]`` table of ``PlannerProblem.from_toml``)."""


def _synthetic_polar() -> str:
    """A three-column ``.pol`` (TWS 6, 8, 12 kn) derived from the shipped one-column table."""
    rows = [r for r in (_DATA / "sun_odyssey_40_8kn.pol").read_text().splitlines()
            if r.strip() and not r.startswith("#")][1:]
    out = ["TWA\\TWS;6;8;12"]
    for r in rows:
        a, s = r.split()
        v = float(s)
        out.append(f"{a};{0.8 * v:.2f};{v:.2f};{1.2 * v:.2f}")
    return "\n".join(out) + "\n"


def base_documents(kind: str) -> list[tuple[str, Any]]:
    """The valid starting points of a kind: ``(label, document)``.

    Documents are dicts for the TOML kinds, text for ``polar``. A study document's
    scenario paths are relative to the ``studies/`` folder that :func:`write_case` sets up.
    """
    if kind == "scenario":
        docs = [(p.name, _read(p)) for p in sorted(_SCENARIOS.glob("*.toml"))]
        return [("tiny_scenario.toml", _read(_TESTDATA / "tiny_scenario.toml")),
                _resolved(kind), *docs]
    if kind == "boat":
        return [("xiao_jouffroy_12m.toml", _read(_DATA / "xiao_jouffroy_12m.toml"))]
    if kind == "study":
        return [("tiny_study.toml", _read(_TESTDATA / "tiny_study.toml")),
                ("comparison_winds.toml", _read(_STUDIES / "comparison_winds.toml")),
                ("comparison_200.toml", _read(_STUDIES / "comparison_200.toml")),
                _resolved(kind)]
    if kind == "planner":
        rel = copy.deepcopy(PLANNER_BASE)
        rel["planner"]["polar"] = {"source": "boat.pol", "wind_speed": 4.0}
        whole = copy.deepcopy(PLANNER_BASE["planner"])
        full = _resolved(kind)
        full[1]["planner"]["polar"]["max_speed"] = 4.0
        return [("planner.toml", copy.deepcopy(PLANNER_BASE)), ("planner_relpolar.toml", rel),
                ("planner_whole.toml", whole), full]
    if kind == "polar":
        return [("sun_odyssey_40_8kn.pol", (_DATA / "sun_odyssey_40_8kn.pol").read_text()),
                ("three_columns.pol", _synthetic_polar())]
    raise KeyError(kind)


_BASES: dict[str, list[tuple[str, Any]]] = {}


def _bases(kind: str) -> list[tuple[str, Any]]:
    if kind not in _BASES:
        _BASES[kind] = base_documents(kind)
    return _BASES[kind]


# ------------------------------------------------------------------------------- mutations

RAW = "\x00raw\x00"
"""Placeholder written by ``tomli_w`` and replaced by a raw TOML literal afterwards."""

BAD_VALUES: tuple[Any, ...] = (
    math.nan, math.inf, -math.inf, 1e300, -1e300, -1.0, -1, 0, 0.0, 1e-300, "", "ünï ☃ 𝄞",
    "../../escape/evil", {"nested": 1.0}, [], [1.0, math.nan], True, 2**63 - 1, -(2**63),
    "1.0", "nan", 1, 3.5, 1e9, 1e6, -1e-9,
)
"""Replacement values: wrong types, non-finite, huge, negative, zero, empty, unicode, tables."""

RAW_LITERALS = ("18446744073709551616", "1e999", "-1e999", "+nan", "0x7fffffffffffffff",
                "1979-05-27T07:32:00Z", "-0.0")
"""Values only a raw TOML literal gives: 2**64 (tomllib accepts big ints), overflow to inf."""

UNKNOWN_KEYS = ("zz_unknown", "ключ", "Name", "dt ")


@dataclass(repr=False)
class Case:
    """One mutated input.

    Attributes
    ----------
    kind
        The loader (one of :data:`KINDS`).
    base
        Label of the valid file it started from.
    op
        The mutation (``replace``, ``drop``, ``add``, ``raw``, ``truncate``, ``binary``, ...).
    path
        Key path of a document mutation (``None`` for whole-file mutations).
    value
        The replacement (repr), for the report.
    doc
        The mutated document (dict or text), when it is still one.
    data
        Raw bytes to write instead of the document (``None``: serialise ``doc``).
    directory
        Create a directory at the file's path instead of a file.
    """

    kind: str
    base: str
    op: str
    path: tuple | None = None
    value: str = ""
    doc: Any = None
    data: bytes | None = None
    directory: bool = False
    raw_literal: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def key(self) -> str | None:
        """Last string component of the mutated key path (what an error must name)."""
        if self.path is None:
            return None
        names = [str(p) for p in self.path if isinstance(p, str)]
        return names[-1] if names else None

    def __repr__(self) -> str:
        return f"Case<{self.describe()}>"

    def describe(self) -> str:
        """One line for reports: base, mutation, key and value."""
        where = ".".join(str(p) for p in self.path) if self.path else ""
        return f"{self.kind}:{self.base} {self.op} {where} {self.value}".strip()


def _nodes(doc: Any, prefix: tuple = ()) -> list[tuple[tuple, Any]]:
    """Every (path, value) under ``doc`` (tables, arrays and scalars), root excluded."""
    out: list[tuple[tuple, Any]] = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.append(((*prefix, k), v))
            out.extend(_nodes(v, (*prefix, k)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.append(((*prefix, i), v))
            out.extend(_nodes(v, (*prefix, i)))
    return out


def _pick_path(doc: Any, ch: Any, tables_only: bool = False) -> tuple:
    """A key path, chosen table by table (so that a long array does not crowd out the
    scalars): at each level stop at the container (1 in 3) or descend into a child."""
    path: tuple = ()
    cur = doc
    while True:
        if isinstance(cur, dict) and cur:
            keys: list = list(cur)
        elif isinstance(cur, list) and cur:
            keys = list(range(len(cur)))
        else:
            return path
        if tables_only:
            keys = [k for k in keys if isinstance(cur[k], dict | list)]
            if not keys:
                return path
        if path and ch.choice((False, False, True)):
            return path
        k = ch.choice(keys)
        path, cur = (*path, k), cur[k]


def _get(doc: Any, path: tuple) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _set(doc: Any, path: tuple, value: Any) -> None:
    _get(doc, path[:-1])[path[-1]] = value


def _dumps(doc: dict, raw: str | None = None) -> bytes:
    text = tomli_w.dumps(doc)
    if raw is not None:
        text = text.replace(tomli_w.dumps({"k": RAW})[4:-1], raw)
    return text.encode()


def _serialise(case: Case) -> bytes:
    if case.data is not None:
        return case.data
    if isinstance(case.doc, str):
        return case.doc.encode()
    return _dumps(case.doc, case.raw_literal)


def _mutate_doc(kind: str, label: str, doc: dict, ch: Any) -> Case:
    nodes = _nodes(doc)
    op = ch.choice(("replace", "replace", "replace", "drop", "add", "raw", "table"))
    if op in ("replace", "raw", "drop"):
        path = _pick_path(doc, ch)
        if op == "drop":
            parent = _get(doc, path[:-1])
            if isinstance(parent, list):
                del parent[path[-1]]
            else:
                del parent[path[-1]]
            return Case(kind, label, "drop", path, doc=doc)
        if op == "raw":
            lit = ch.choice(RAW_LITERALS)
            _set(doc, path, RAW)
            return Case(kind, label, "raw", path, lit, doc=doc, raw_literal=lit)
        val = copy.deepcopy(ch.choice(BAD_VALUES))
        _set(doc, path, val)
        return Case(kind, label, "replace", path, repr(val), doc=doc)
    if op == "table":  # a scalar where a table goes, or a table where a scalar goes
        tables = [(p, v) for p, v in nodes if isinstance(v, dict)] or nodes
        path, _ = ch.choice(tables)
        val = ch.choice((1.0, "text", [1, 2], {"x": {"y": 1}}))
        _set(doc, path, copy.deepcopy(val))
        return Case(kind, label, "table", path, repr(val), doc=doc)
    # add an unknown key to the root or to one of the tables
    tables = [((), doc)] + [(p, v) for p, v in nodes if isinstance(v, dict)]
    path, table = ch.choice(tables)
    name = ch.choice(UNKNOWN_KEYS)
    table[name] = ch.choice((1.0, "x", {"a": 1}))
    return Case(kind, label, "add", (*path, name), doc=doc)


_POL_CELLS = ("nan", "inf", "-inf", "1e300", "-1", "0", "", "ünï", "abc", "1,5", "1e999",
              "-0", "180.5", "-5", "1e-300", "TWA")


def _mutate_polar(label: str, text: str, ch: Any) -> Case:
    lines = text.splitlines()
    head = [i for i, ln in enumerate(lines) if ln.strip() and not ln.startswith("#")]
    sep = ";" if ";" in lines[head[0]] else "\t"
    split = [ln.split(sep) if i in head else None for i, ln in enumerate(lines)]
    op = ch.choice(("cell", "cell", "cell", "drop_row", "dup_row", "drop_cell", "add_cell",
                    "header", "swap_rows"))
    i = ch.choice(head)
    row = split[i]
    if op == "cell":
        j = ch.integer(0, len(row) - 1)
        val = ch.choice(_POL_CELLS)
        row[j] = val
        where: tuple = (f"line {i + 1}", j)
    elif op == "drop_row":
        split[i] = None
        lines[i] = ""
        where, val = (f"line {i + 1}",), ""
    elif op == "dup_row":
        split.insert(i, list(row))
        lines.insert(i, "")
        where, val = (f"line {i + 1}",), ""
    elif op == "drop_cell":
        del row[ch.integer(0, len(row) - 1)]
        where, val = (f"line {i + 1}",), ""
    elif op == "add_cell":
        row.append(ch.choice(_POL_CELLS))
        where, val = (f"line {i + 1}",), row[-1]
    elif op == "header":
        split[head[0]][0] = ch.choice(("", "TWS\\TWA", "twa/tws", "speed", "\ufeffTWA\\TWS"))
        where, val = ("header",), split[head[0]][0]
    else:
        k = ch.choice(head[1:])
        split[i], split[k] = split[k], split[i]
        where, val = (f"lines {i + 1},{k + 1}",), ""
    out = [sep.join(r) if r is not None else ln for r, ln in zip(split, lines, strict=True)]
    return Case("polar", label, op, None, f"{where} {val!r}", doc="\n".join(out) + "\n",
                extra={"where": where})


_WHOLE = ("truncate", "binary", "empty", "directory", "invalid_utf8", "nul", "bom",
          "syntax", "missing")


def _whole_file(kind: str, label: str, doc: Any, ch: Any) -> Case:
    op = ch.choice(_WHOLE)
    full = doc.encode() if isinstance(doc, str) else _dumps(doc)
    if op == "truncate":
        n = ch.integer(0, max(len(full) - 1, 0))
        return Case(kind, label, op, value=f"at byte {n}", data=full[:n])
    if op == "binary":
        return Case(kind, label, op, data=ch.binary(1, 64) + b"\xff\xfe\x00")
    if op == "empty":
        return Case(kind, label, op, data=b"")
    if op == "directory":
        return Case(kind, label, op, directory=True)
    if op == "missing":
        return Case(kind, label, op, extra={"missing": True})
    if op == "invalid_utf8":
        n = ch.integer(0, len(full))
        return Case(kind, label, op, value=f"at byte {n}", data=full[:n] + b"\xc3\x28" +
                    full[n:])
    if op == "nul":
        n = ch.integer(0, len(full))
        return Case(kind, label, op, value=f"at byte {n}", data=full[:n] + b"\x00" + full[n:])
    if op == "bom":
        return Case(kind, label, op, data=b"\xef\xbb\xbf" + full)
    # syntax: duplicate a line, or drop one character
    lines = full.split(b"\n")
    n = ch.integer(0, max(len(lines) - 1, 0))
    if ch.choice((True, False)):
        lines.insert(n, lines[n])
        return Case(kind, label, op, value=f"line {n + 1} twice", data=b"\n".join(lines))
    c = ch.integer(0, max(len(full) - 1, 0))
    return Case(kind, label, op, value=f"byte {c} removed", data=full[:c] + full[c + 1:])


def make_case(kind: str, ch: Any, bases: list[tuple[str, Any]] | None = None) -> Case:
    """One mutated input of ``kind``: a value mutation (mostly) or a whole-file one.

    Parameters
    ----------
    kind
        One of :data:`KINDS`.
    ch
        A :class:`DrawChooser` or a :class:`RandomChooser`.
    bases
        Valid starting documents (default: :func:`base_documents`).
    """
    label, doc = ch.choice(bases or _bases(kind))
    doc = copy.deepcopy(doc)
    what = ch.choice(("value", "value", "value", "file", "valid"))
    if what == "valid":
        return Case(kind, label, "none", doc=doc)
    if what == "file":
        return _whole_file(kind, label, doc, ch)
    if kind == "polar":
        return _mutate_polar(label, doc, ch)
    return _mutate_doc(kind, label, doc, ch)


@st.composite
def cases(draw: Any, kind: str, bases: list[tuple[str, Any]] | None = None) -> Case:
    """Hypothesis strategy of :func:`make_case`."""
    return make_case(kind, DrawChooser(draw), bases)


# ------------------------------------------------------------------------------- on disk


def _prepare(folder: Path) -> None:
    """Side files the bases refer to: shipped scenarios, the tiny scenario, a ``.pol``."""
    (folder / "scenarios").mkdir(parents=True, exist_ok=True)
    (folder / "studies").mkdir(exist_ok=True)
    for p in _SCENARIOS.glob("*.toml"):
        if not (folder / "scenarios" / p.name).exists():
            shutil.copy(p, folder / "scenarios" / p.name)
    shutil.copy(_TESTDATA / "tiny_scenario.toml", folder / "studies" / "tiny_scenario.toml")
    shutil.copy(_DATA / "sun_odyssey_40_8kn.pol", folder / "studies" / "boat.pol")


def write_case(case: Case, folder: Path, stem: str = "input") -> Path:
    """Write ``case`` under ``folder`` (with the side files it needs); returns the path.

    Files go to ``folder/studies/`` so that study files find ``../scenarios/`` and the
    tiny scenario, and planner files find ``boat.pol`` next to them.
    """
    _prepare(folder)
    suffix = ".pol" if case.kind == "polar" else ".toml"
    path = folder / "studies" / f"{stem}{suffix}"
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()
    if case.extra.get("missing"):
        return path
    if case.directory:
        path.mkdir()
        (path / "inside.toml").write_text("x = 1\n")
        return path
    path.write_bytes(_serialise(case))
    return path
