"""``YachtAsyncVectorEnv``'s hand-offs: the same episodes as one batched env, and its processes.

The reference is :class:`YachtVectorEnv` of all the boats in one process: whatever the
hand-off (pipe, shared memory with or without spinning, the caller stepping its own batch
or not), every boat must see the same observations, rewards, ends and infos bit for bit
(the same code runs on the same seeds; only where it runs changes). The process tests
check what the hand-off promises: a worker's error raised in the caller with its
traceback, a worker that never answers ends in a time-out, a lost worker is reported, an
orphaned worker exits, ``close()`` leaves no child process, an idle env does not spin.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import sailnav.env.vector_async as vector_async  # noqa: E402
from sailnav.env.handoff import WorkerLost  # noqa: E402
from sailnav.env.vector import YachtVectorEnv  # noqa: E402
from sailnav.env.vector_async import YachtAsyncVectorEnv  # noqa: E402
from sailnav.errors import ConfigError  # noqa: E402
from sailnav.study.commands import scenario_path  # noqa: E402
from sailnav.study.scenario import load_scenario  # noqa: E402

VARIANTS = {
    "pipe": {"handoff": "pipe", "inline": False},
    "pipe-inline": {"handoff": "pipe", "inline": True},
    "shared": {"handoff": "shared", "inline": False},
    "shared-block": {"handoff": "shared", "inline": False, "spin": 0.0},
    "shared-inline": {"handoff": "shared", "inline": True},
    "shared-inline-block": {"handoff": "shared", "inline": True, "spin": 0.0},
}
POSIX = pytest.mark.skipif(not hasattr(signal, "SIGSTOP"), reason="needs POSIX signals")


@pytest.fixture(scope="module")
def short():
    """The tacking case cut to 8 s (40 steps): random actions end episodes often."""
    return load_scenario(scenario_path("tacking_deterministic")).with_changes(duration=8.0)


def _same(a, b, path="info"):
    """Two step results or infos equal exactly (arrays bit for bit, None where None)."""
    if isinstance(a, tuple):
        assert len(a) == len(b), path
        for j, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{path}[{j}]")
    elif isinstance(a, dict):
        assert set(a) == set(b), path
        for key in a:
            _same(a[key], b[key], f"{path}[{key!r}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert a.shape == b.shape, path
        for x, y in zip(a, b, strict=True):
            _same(x, y, path)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype, path
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert a == b, path


def _lockstep(one, split, actions, seed):
    """Step both with the same actions; every output identical. Returns the boats' ends."""
    _same(one.reset(seed=seed), split.reset(seed=seed))
    ends = 0
    for a in actions:
        r1, r2 = one.step(a), split.step(a)
        for x, y in zip(r1, r2, strict=True):
            _same(x, y)
        ends += int(np.sum(r1[2] | r1[3]))
    return ends


def _children_alive(pids):
    return [pid for pid in pids if _alive(pid)]


def _alive(pid):
    """Whether ``pid`` runs (a zombie awaiting its reaper has ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


# ------------------------------------------------------------------ the same episodes
@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_every_handoff_sails_what_one_batched_env_sails(short, variant, mode):
    one = YachtVectorEnv(5, short, autoreset_mode=mode)
    split = YachtAsyncVectorEnv(5, short, workers=2, autoreset_mode=mode, **VARIANTS[variant])
    try:
        actions = np.random.default_rng(3).uniform(-1.2, 1.2, (100, 5, 2)).astype(np.float32)
        assert _lockstep(one, split, actions, seed=4) >= 10  # autoresets on both workers
    finally:
        split.close()


@pytest.mark.parametrize("variant", ["pipe", "shared-inline"])
def test_two_boats_three_workers_and_discrete_actions(short, variant):
    kw = {"action": "discrete", "expert_info": True}  # the full info: pickled, not shared
    one = YachtVectorEnv(3, short, **kw)
    split = YachtAsyncVectorEnv(3, short, workers=3, **kw, **VARIANTS[variant])
    try:
        actions = np.random.default_rng(5).integers(0, 25, (60, 3))
        assert _lockstep(one, split, actions, seed=[9, 30, 2]) >= 3
    finally:
        split.close()


def test_seedless_resets_and_partial_resets_follow_the_batched_env(short):
    sc = short.with_changes(duration=1.0)  # 5 steps
    one = YachtVectorEnv(4, sc, autoreset_mode="Disabled")
    split = YachtAsyncVectorEnv(4, sc, workers=2, autoreset_mode="Disabled")
    try:
        _same(one.reset(seed=1), split.reset(seed=1))
        a = np.zeros((4, 2), dtype=np.float32)
        for _ in range(5):
            _same(one.step(a), split.step(a))
        for mask in ([True, False, False, False], [False, False, True, True],
                     [False, True, False, False]):
            m = np.array(mask)
            _same(one.reset(options={"reset_mask": m}), split.reset(options={"reset_mask": m}))
        _same(one.step(a), split.step(a))
        # a stepped ended boat raises in its worker; the caller raises it
        for _ in range(4):
            _same(one.step(a), split.step(a))
        with pytest.raises(RuntimeError, match="reset"):
            split.step(a)
    finally:
        split.close()


def test_spaces_and_dtypes(short):
    split = YachtAsyncVectorEnv(4, short, workers=2)
    try:
        one = YachtVectorEnv(4, short)
        assert split.single_observation_space == one.single_observation_space
        assert split.observation_space == one.observation_space
        assert split.action_space == one.action_space
        assert split.metadata["autoreset_mode"] is gym.vector.AutoresetMode.NEXT_STEP
        obs, info = split.reset(seed=0)
        assert obs in split.observation_space and list(info["seed"]) == [0, 1, 2, 3]
        obs, rew, term, trunc, info = split.step(split.action_space.sample())
        assert obs.dtype == np.float32 and obs in split.observation_space
        assert (rew.dtype, term.dtype, trunc.dtype) == (np.float64, np.bool_, np.bool_)
        assert info["t"] == pytest.approx([0.2] * 4) and info["_status"].all()
        assert info["status"].dtype == object and list(info["status"]) == ["running"] * 4
        assert len(split.worker_pids) == 1  # inline: the caller steps the first batch
    finally:
        split.close()


def test_one_inline_worker_starts_no_process(short):
    split = YachtAsyncVectorEnv(2, short, workers=1, inline=True)
    assert split.worker_pids == []
    _same(YachtVectorEnv(2, short).reset(seed=3), split.reset(seed=3))
    split.close()


# ------------------------------------------------------------------ the processes
def _failing_batch(parent):
    class Failing(YachtVectorEnv):
        def step(self, actions):
            if os.getpid() != parent:
                raise ValueError("boom in the worker")
            return super().step(actions)

    return Failing


@pytest.mark.parametrize("variant", ["pipe", "shared", "shared-inline"])
def test_a_workers_error_is_raised_in_the_caller_with_its_traceback(short, variant,
                                                                     monkeypatch):
    monkeypatch.setattr(vector_async, "YachtVectorEnv", _failing_batch(os.getpid()))
    split = YachtAsyncVectorEnv(2, short, workers=2, context="fork", **VARIANTS[variant])
    try:
        split.reset(seed=0)
        with pytest.raises(RuntimeError, match="boom in the worker") as err:
            split.step(np.zeros((2, 2), dtype=np.float32))
        assert "Traceback" in str(err.value) and "in step" in str(err.value)
        split.reset(seed=0)  # the worker answered: the env is still in step
    finally:
        split.close()


@pytest.mark.parametrize("variant", ["pipe", "shared", "shared-inline"])
def test_close_leaves_no_child_process(short, variant):
    split = YachtAsyncVectorEnv(3, short, workers=3, **VARIANTS[variant])
    pids = split.worker_pids
    assert len(pids) == 3 - VARIANTS[variant]["inline"] and _children_alive(pids) == pids
    split.reset(seed=0)
    split.step(np.zeros((3, 2), dtype=np.float32))
    split.close()
    assert _children_alive(pids) == []
    assert not set(pids) & {p.pid for p in mp.active_children()}


@POSIX
@pytest.mark.parametrize("variant", ["pipe", "shared", "shared-inline"])
def test_a_worker_that_never_answers_times_out(short, variant):
    split = YachtAsyncVectorEnv(2, short, workers=2, timeout=0.3, **VARIANTS[variant])
    pid = split.worker_pids[-1]
    try:
        split.reset(seed=0)
        os.kill(pid, signal.SIGSTOP)
        t0 = time.monotonic()
        with pytest.raises(TimeoutError, match="did not answer within 0.3 s"):
            split.step(np.zeros((2, 2), dtype=np.float32))
        assert time.monotonic() - t0 < 5.0
        with pytest.raises(RuntimeError, match="close"):
            split.step(np.zeros((2, 2), dtype=np.float32))
    finally:
        os.kill(pid, signal.SIGCONT)
        split.close()
    assert _children_alive([pid]) == []


@POSIX
def test_a_lost_worker_is_reported(short):
    split = YachtAsyncVectorEnv(2, short, workers=2, inline=False)
    try:
        split.reset(seed=0)
        os.kill(split.worker_pids[1], signal.SIGKILL)
        with pytest.raises(WorkerLost, match="exited with code -9"):
            split.step(np.zeros((2, 2), dtype=np.float32))
    finally:
        split.close()
    assert _children_alive(split.worker_pids) == []


@POSIX
@pytest.mark.parametrize("handoff", ["pipe", "shared"])
def test_an_orphaned_worker_exits(handoff):
    script = textwrap.dedent(f"""
        import os, signal, sys
        from sailnav.env.vector_async import YachtAsyncVectorEnv
        env = YachtAsyncVectorEnv(2, "tacking_deterministic", workers=2, inline=False,
                                  handoff={handoff!r})
        env.reset(seed=0)
        print(*env.worker_pids, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env=env, timeout=120)
    pids = [int(p) for p in out.stdout.split()]
    assert len(pids) == 2, out.stderr
    deadline = time.monotonic() + 10.0
    while _children_alive(pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _children_alive(pids) == []


def _cpu_seconds(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_an_idle_env_stops_spinning(short):
    split = YachtAsyncVectorEnv(2, short, workers=2, inline=False, spin=0.01)
    try:
        split.reset(seed=0)
        split.step(np.zeros((2, 2), dtype=np.float32))
        time.sleep(0.1)  # past the spin budget: the workers block on their semaphores
        before = [_cpu_seconds(p) for p in split.worker_pids]
        time.sleep(1.0)
        used = [_cpu_seconds(p) - b for p, b in zip(split.worker_pids, before, strict=True)]
        assert max(used) < 0.1  # a spinning worker would have used about 1 s
    finally:
        split.close()


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(("kwargs", "key"), [
    ({"handoff": "socket"}, "handoff"), ({"spin": -1e-3}, "spin"), ({"spin": 2.0}, "spin"),
    ({"spin": float("nan")}, "spin"), ({"timeout": 0.0}, "timeout"),
    ({"timeout": True}, "timeout"), ({"inline": 1}, "inline"), ({"workers": 3}, "workers"),
])
def test_bad_arguments_name_the_key(kwargs, key):
    with pytest.raises(ConfigError) as err:
        YachtAsyncVectorEnv(2, "tacking_deterministic", **kwargs)
    assert err.value.key == key and "sailnav/Yacht-v0" in str(err.value)


# ------------------------------------------------------------------ the shared info
def test_the_shared_info_holds_the_lean_info_and_refuses_any_other(short):
    from sailnav.env.shared_info import SharedInfo

    vec = YachtVectorEnv(3, short)
    vec.reset(seed=0)
    info = vec.step(np.zeros((3, 2), dtype=np.float32))[4]
    info["status"][1] = "capsized"
    info["_leg"][2] = False
    shared = SharedInfo(5, mp.get_context())
    assert shared.put(info, 2, 5)
    _same(shared.get(2, 5), info)
    attached = SharedInfo(5, buffers=shared.buffers)  # a worker's view of the same memory
    _same(attached.get(2, 5), info)
    assert list(shared.get()["seed"][2:]) == [0, 1, 2]
    refused = [{**info, "x_est": np.zeros((3, 8))},
               {**info, "t": info["t"].astype(np.float32)},
               {**info, "status": np.array(["running", "sinking", "running"], dtype=object)},
               {k: v for k, v in info.items() if k != "_t"}]
    assert not any(shared.put(r, 2, 5) for r in refused)


def test_a_vector_env_with_an_info_sink_writes_the_lean_info_it_would_have_returned(short):
    """The sink path (no dict) stores exactly the dict path's info, status and masks too."""
    from functools import partial

    from sailnav.env.shared_info import SharedInfo

    plain, sunk = YachtVectorEnv(3, short), YachtVectorEnv(3, short)
    shared = SharedInfo(4, mp.get_context())
    sunk._info_sink = partial(shared.write, 1)
    plain.reset(seed=4)
    sunk.reset(seed=4)
    actions = np.random.default_rng(3).uniform(-1, 1, (400, 3, 2)).astype(np.float32)
    statuses = set()
    for a in actions:
        *out_plain, info = plain.step(a)
        *out_sunk, got = sunk.step(a)
        for x, y in zip(out_plain, out_sunk, strict=True):
            np.testing.assert_array_equal(x, y)
        if got is None:  # written to the sink
            got = shared.get(1, 4)
        _same(got, info)
        statuses |= set(info["status"].tolist())
    assert len(statuses) >= 2  # episodes ended within the run (autoresets included)
