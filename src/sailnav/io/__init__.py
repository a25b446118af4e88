"""Output safety shared by every result object and command.

- :mod:`~sailnav.io.atomic`: atomic writes (a temporary name in the same folder, renamed
  into place when complete; stale temporaries of dead processes swept), and the check that
  an output folder can be written before any computation.
- :mod:`~sailnav.io.names`: the rule for names that become file names (no path separators,
  no ``..``: outputs never leave their folder whatever a file says).
- :mod:`~sailnav.io.jsonsafe`: JSON without ``NaN``/``Infinity`` (non-finite numbers are
  written as ``null``).
- :mod:`~sailnav.io.runset`: a run's identity (scenario, controller, seed, configuration
  hash), the lock that keeps two writers apart, and the manifest, written last, that tells a
  complete set of files from a partial one.
- :mod:`~sailnav.io.versions`: package versions for result metadata.
"""

from sailnav.io.atomic import atomic_path, atomic_write_text, ensure_writable
from sailnav.io.jsonsafe import dumps_json, jsonable
from sailnav.io.names import NAME_RULE, SafeName, check_name, is_safe_name
from sailnav.io.runset import RunFiles, config_hash, read_manifest, verify_manifest
from sailnav.io.versions import package_versions

__all__ = [
    "NAME_RULE",
    "RunFiles",
    "SafeName",
    "atomic_path",
    "atomic_write_text",
    "check_name",
    "config_hash",
    "dumps_json",
    "ensure_writable",
    "is_safe_name",
    "jsonable",
    "package_versions",
    "read_manifest",
    "verify_manifest",
]
