"""Property: every ``sailnav`` subcommand, with mutated arguments, exits with a documented code.

Each call runs ``sailnav.cli.main(argv)`` in a forked child (:func:`harness.run_cli`) with a
wall-clock limit, so that a hang is a failure and not a frozen suite, and with a bound on
its address space, so that an unbounded allocation ends in a ``MemoryError``. The property:
the call returns or raises ``SystemExit`` with an ``ExitCode`` value other than 70
(argparse's 2 included), raises nothing else, finishes in time, and creates no file
outside its ``--out`` folder (a scenario named ``../../escape/evil`` included).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

from .cli_cases import COMMANDS, TIME_LIMITS, allowed_outputs, make_cli_case, prepare_workspace
from .harness import run_cli, warm_imports
from .strategies import DrawChooser

_EXAMPLES = max(3, settings().max_examples // 8)
"""Examples per command: 3 in the default profile, 125 in the thorough one."""

_CHEAP = _EXAMPLES < 10
"""Small profile: shorter time limits, and no valid (ten-second) ``analyze`` run."""

warm_imports()


@pytest.mark.parametrize("command", COMMANDS)
def test_command_exits_with_documented_code(command):
    @settings(max_examples=_EXAMPLES, phases=[Phase.explicit, Phase.reuse, Phase.generate])
    @given(st.data())
    def prop(data):
        with tempfile.TemporaryDirectory(prefix="sailnav-fuzz-cli-") as tmp:
            ws = prepare_workspace(Path(tmp))
            case = make_cli_case(command, DrawChooser(data.draw), ws, cheap=_CHEAP)
            out = run_cli(case.argv, ws.root, ws.cwd, allowed_outputs(case.argv, ws.cwd),
                          TIME_LIMITS[command] * (0.6 if _CHEAP else 1.0))
            assert not out.failed, f"{case.describe()}: {out.category}: {out.detail}"

    prop()
