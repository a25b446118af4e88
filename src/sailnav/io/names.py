"""Names that become file names: one rule, checked where a file gives the name."""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import AfterValidator

__all__ = ["NAME_RULE", "SafeName", "check_name", "is_safe_name"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,119}$")
NAME_RULE = ("1-120 letters, digits, '.', '_' and '-', starting with a letter or digit "
             "(no path separators, no '..')")


def is_safe_name(name: str) -> bool:
    """Whether ``name`` can be used as a file stem inside an output folder."""
    return isinstance(name, str) and bool(_NAME.match(name)) and ".." not in name


def check_name(name: str) -> str:
    """Return ``name`` if it is a safe file stem, else raise ``ValueError`` with the rule."""
    if not is_safe_name(name):
        raise ValueError(f"{name!r} is not a valid name: use {NAME_RULE}")
    return name


SafeName = Annotated[str, AfterValidator(check_name)]
"""A pydantic string type for names used in file names."""
