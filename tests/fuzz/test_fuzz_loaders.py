"""Property: every loader either loads a valid object or raises a ConfigError naming the file.

Inputs are the shipped files mutated (:mod:`tests.fuzz.strategies`): a key dropped or
added, a value replaced by a wrong type, NaN, inf, huge, negative, zero, empty, unicode or
a table; whole files truncated, binary, empty, invalid UTF-8, a directory, missing. Two
separate properties: nothing but ``ConfigError`` escapes (and it names the file and the
mutated key), and what loads holds only finite floats.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import given

from .harness import check_loader
from .strategies import KINDS, cases, write_case


def _outcome(kind, case):
    with tempfile.TemporaryDirectory(prefix="sailnav-fuzz-") as tmp:
        path = write_case(case, Path(tmp).resolve())
        return check_loader(kind, case, path)


@pytest.mark.parametrize("kind", KINDS)
def test_loader_raises_only_config_error_naming_file_and_key(kind):
    @given(cases(kind))
    def prop(case):
        out = _outcome(kind, case)
        assert out.category not in ("traceback", "no-file", "no-key", "hang"), \
            f"{case.describe()}: {out.category}: {out.detail}"

    prop()


@pytest.mark.parametrize("kind", KINDS)
def test_loaded_object_has_only_finite_floats(kind):
    @given(cases(kind))
    def prop(case):
        out = _outcome(kind, case)
        assert out.category != "garbage", f"{case.describe()}: {out.detail}"

    prop()


@pytest.mark.parametrize("kind", KINDS)
def test_shipped_files_load(kind):
    from .strategies import Case, base_documents

    for label, doc in base_documents(kind):
        out = _outcome(kind, Case(kind, label, "none", doc=doc))
        assert out.category == "ok", f"{label}: {out.category}: {out.detail}"
