"""Exit codes of every ``sailnav`` command, one meaning each.

=====  ===================  ==============================================================
code   name                 meaning
=====  ===================  ==============================================================
0      ``OK``               the job finished: runs completed or arrived, every study run
                            executed (capsizes inside a study are results, not failures)
1      ``ABNORMAL``         a run ended abnormally (capsized, non-finite state, left the
                            domain, timed out), or a study run raised or timed out
2      ``BAD_INPUT``        invalid input (file, key or argument); nothing was computed
3      ``CONTROLLER``       the run finished but its controller failed: the share of
                            control steps that fell back exceeded the threshold
4      ``OUTPUT``           the results could not be written (what could be kept is named)
70     ``INTERNAL``         an unexpected error inside sailnav (a bug: please report it,
                            with ``SAILNAV_DEBUG=1`` for the traceback)
130    ``INTERRUPTED``      interrupted (SIGINT/SIGTERM); finished work is kept
=====  ===================  ==============================================================
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["FALLBACK_WARN_FRACTION", "ExitCode"]

FALLBACK_WARN_FRACTION = 0.2
"""Share of control steps with a solver fallback above which a run warns and exits 3."""


class ExitCode(IntEnum):
    """Process exit status of a ``sailnav`` command (see the module table)."""

    OK = 0
    ABNORMAL = 1
    BAD_INPUT = 2
    CONTROLLER = 3
    OUTPUT = 4
    INTERNAL = 70
    INTERRUPTED = 130
