"""``YachtAsyncVectorEnv``: the boats split over processes, a batch per process.

The boats are split into ``workers`` contiguous batches (boats ``0 .. n/w - 1`` in the
first, and so on); each batch is a :class:`~sailnav.env.vector.YachtVectorEnv` stepped by
its own process, so the inter-process cost is paid once per batch and step, not once per
boat. With ``inline=True`` the calling process steps the first batch itself while the
worker processes step theirs (``workers - 1`` worker processes): one hand-off fewer per
step, and the caller's own computing overlaps the workers'.

Actions, observations, rewards, the terminated and truncated flags and the lean info
(:class:`~sailnav.env.shared_info.SharedInfo`) live in shared memory. The command and the
reply of a step go through a :mod:`~sailnav.env.handoff` link: ``handoff="shared"`` (a
shared sequence number read in a loop for up to ``spin`` seconds, then a semaphore) or
``handoff="pipe"`` (a pickled message each way, the info dict pickled too). Boat ``i``
sails exactly what boat ``i`` of one ``YachtVectorEnv`` of all the boats sails (the same
seeds, the same autoreset) whatever the hand-off. See ``docs/env.md``.
"""

from __future__ import annotations

import multiprocessing as mp
import traceback
from functools import partial
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sailnav.env.handoff import HANDOFFS, PipeLink, SharedLink, make_link
from sailnav.env.shared_info import SharedInfo
from sailnav.env.vector import (
    MAX_ENVS,
    YachtVectorEnv,
    _autoreset_mode,
    check_count,
    reset_arguments,
)
from sailnav.env.yacht_env import ENV_SOURCE, resolve_scenario
from sailnav.errors import ConfigError

__all__ = ["DEFAULT_SPIN", "DEFAULT_TIMEOUT", "MAX_SPIN", "YachtAsyncVectorEnv"]

DEFAULT_SPIN = 1e-3
"""Seconds a wait spins on the shared sequence number before it blocks (``spin``)."""

MAX_SPIN = 1.0
"""The largest ``spin`` (s)."""

DEFAULT_TIMEOUT = 600.0
"""Seconds the caller waits for a worker's reply before :class:`TimeoutError`."""

# commands and replies of a link
_STEP, _RESET, _CLOSE = 1, 2, 3
_OK, _OK_INFO, _ERROR = 0, 1, 2


def _shared(ctx: Any, shape: tuple[int, ...], dtype: Any) -> tuple[Any, np.ndarray]:
    """A shared buffer and a NumPy view of it."""
    dtype = np.dtype(dtype)
    raw = ctx.RawArray("b", max(1, int(np.prod(shape)) * dtype.itemsize))
    return raw, np.frombuffer(raw, dtype=dtype, count=int(np.prod(shape))).reshape(shape)


def _views(buffers: dict[str, tuple[Any, tuple[int, ...], str]], lo: int, hi: int
           ) -> dict[str, np.ndarray]:
    out = {}
    for name, (raw, shape, dtype) in buffers.items():
        a = np.frombuffer(raw, dtype=np.dtype(dtype), count=int(np.prod(shape)))
        out[name] = a.reshape(shape)[lo:hi]
    return out


def _store(v: dict[str, np.ndarray], result: tuple[Any, ...]) -> dict[str, Any]:
    """A batch's step result into its views of the shared arrays; its info returned."""
    obs, rew, term, trunc, info = result
    v["obs"][:], v["rewards"][:] = obs, rew
    v["terminated"][:], v["truncated"][:] = term, trunc
    return info


def _worker(link: SharedLink | PipeLink, lo: int, hi: int, n: int, scenario: Any,
            settings: dict[str, Any], buffers: dict[str, tuple[Any, tuple[int, ...], str]],
            info_buffers: dict[str, Any] | None) -> None:
    """Step the boats ``lo .. hi - 1`` on command; results into the shared buffers."""
    link.attach()
    try:
        env = YachtVectorEnv(hi - lo, scenario, **settings)
        v = _views(buffers, lo, hi)
        shared = None if info_buffers is None else SharedInfo(n, buffers=info_buffers)
        if shared is not None:
            env._info_sink = partial(shared.write, lo)
    except Exception:  # noqa: BLE001  (reported to the parent, which raises)
        link.reply(_ERROR, traceback.format_exc())
        return
    link.reply(_OK)
    while True:
        got = link.receive()
        if got is None:  # the parent is gone
            return
        command, data = got
        try:
            if command == _STEP:
                info = _store(v, env.step(v["actions"]))
                if info is None or (shared is not None and shared.put(info, lo, hi)):
                    link.reply(_OK)
                else:
                    link.reply(_OK_INFO, info)
            elif command == _RESET:
                obs, info = env.reset(seed=data[0], options=data[1])
                v["obs"][:] = obs
                link.reply(_OK_INFO, info)
            elif command == _CLOSE:
                env.close()
                link.reply(_OK)
                return
        except Exception:  # noqa: BLE001
            link.reply(_ERROR, traceback.format_exc())


def _merge(parts: list[dict[str, Any]], sizes: list[int]) -> dict[str, Any]:
    """The workers' info dicts joined boat-wise (missing keys: masked out)."""
    keys: list[str] = []
    for p in parts:
        keys += [k for k in p if k not in keys]
    out: dict[str, Any] = {}
    for key in keys:
        if key.startswith("_"):
            continue
        sample = next(p[key] for p in parts if key in p)
        if isinstance(sample, dict):
            out[key] = _merge([p.get(key, {}) for p in parts], sizes)
        else:
            pieces = []
            for p, n in zip(parts, sizes, strict=True):
                if key in p:
                    pieces.append(p[key])
                elif sample.dtype == object:
                    pieces.append(np.full(n, None, dtype=object))
                else:
                    pieces.append(np.zeros((n, *sample.shape[1:]), dtype=sample.dtype))
            out[key] = np.concatenate(pieces)
        out["_" + key] = np.concatenate([p.get("_" + key, np.zeros(n, dtype=bool))
                                         for p, n in zip(parts, sizes, strict=True)])
    return out


def _check_setting(key: str, value: Any, ok: bool, allowed: str) -> None:
    if not ok:
        raise ConfigError(f"{ENV_SOURCE}: key {key!r}: {value!r}; allowed: {allowed}",
                          source=ENV_SOURCE, key=key)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) \
        and not isinstance(value, bool) and np.isfinite(value)


class YachtAsyncVectorEnv(VectorEnv):
    """``num_envs`` boats split over ``workers`` processes, each stepping its batch.

    Parameters
    ----------
    num_envs
        Number of boats (``workers`` to :data:`~sailnav.env.vector.MAX_ENVS`).
    scenario
        As :class:`~sailnav.env.yacht_env.YachtEnv`.
    workers
        Number of processes stepping boats (1 to ``num_envs``); the boats are split into
        contiguous batches as equal as possible, one per process.
    inline
        The calling process steps the first batch itself (so ``workers - 1`` worker
        processes are started) while the others step theirs; ``False``: ``workers``
        worker processes, the caller only hands off and waits.
    handoff
        ``"shared"`` (default): commands and replies through a shared sequence number and
        a semaphore, the lean info in shared memory; ``"pipe"``: a pickled message each
        way per worker and step (see :mod:`sailnav.env.handoff`).
    spin
        With ``handoff="shared"``, the seconds a wait reads the shared sequence number
        before blocking on the semaphore (0 to :data:`MAX_SPIN`; ``0``: block at once).
        Both sides spin: the caller waiting for a reply, a worker waiting for the next
        command; an idle env therefore stops using the cores ``spin`` seconds after its
        last step.
    timeout
        Seconds the caller waits for a worker's reply (a step, a reset, the start)
        before raising :class:`TimeoutError` (> 0).
    context
        The ``multiprocessing`` start method (default: the platform's).
    autoreset_mode, **settings
        As :class:`~sailnav.env.vector.YachtVectorEnv` (``expert_info`` defaults to
        ``False``).

    Raises
    ------
    sailnav.errors.ConfigError
        On a bad argument, naming its key.
    RuntimeError
        When a worker raised (its traceback in the message); the boats of the other
        batches have then been stepped.
    TimeoutError
        When a worker did not answer within ``timeout``; the env is then unusable
        (:meth:`close` it).
    sailnav.env.handoff.WorkerLost
        When a worker process ended while the caller waited for it.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 2, scenario: Any = "tacking_deterministic", *,
                 workers: int = 2, inline: bool = True, handoff: str = "shared",
                 spin: float = DEFAULT_SPIN, timeout: float = DEFAULT_TIMEOUT,
                 context: str | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **settings: Any):
        self._links: list[SharedLink | PipeLink] = []
        self._procs: list[Any] = []
        self._local: YachtVectorEnv | None = None
        self._broken, self.timeout = False, DEFAULT_TIMEOUT
        check_count("num_envs", num_envs, MAX_ENVS, str(MAX_ENVS))
        check_count("workers", workers, int(num_envs), f"num_envs ({num_envs})")
        _check_setting("inline", inline, isinstance(inline, bool), "True or False")
        _check_setting("handoff", handoff, handoff in HANDOFFS,
                       ", ".join(repr(h) for h in HANDOFFS))
        _check_setting("spin", spin, _is_number(spin) and 0.0 <= spin <= MAX_SPIN,
                       f"seconds from 0 to {MAX_SPIN:g}")
        _check_setting("timeout", timeout, _is_number(timeout) and timeout > 0.0,
                       "seconds > 0")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.handoff, self.inline = handoff, inline
        self.spin, self.timeout = float(spin), float(timeout)
        sc = resolve_scenario(scenario)
        settings = {**settings, "autoreset_mode": self.autoreset_mode.value}
        # one boat in the parent: the spaces, and a check of the settings before any fork
        probe = YachtVectorEnv(1, sc, **settings)
        self.num_envs = n = int(num_envs)
        self.single_observation_space = probe.single_observation_space
        self.single_action_space = probe.single_action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_names = probe.observation_names
        self.render_mode = None
        probe.close()
        ctx = mp.get_context(context)
        obs_shape = self.single_observation_space.shape
        act_shape = self.single_action_space.shape
        act_dtype = np.int64 if not act_shape else np.float32
        specs = {"obs": ((n, *obs_shape), "float32"), "actions": ((n, *act_shape), act_dtype),
                 "rewards": ((n,), "float64"), "terminated": ((n,), "bool"),
                 "truncated": ((n,), "bool")}
        buffers = {}
        self._arrays: dict[str, np.ndarray] = {}
        for name, (shape, dtype) in specs.items():
            raw, view = _shared(ctx, shape, dtype)
            buffers[name] = (raw, shape, np.dtype(dtype).str)
            self._arrays[name] = view
        self._info = SharedInfo(n, ctx) if handoff == "shared" else None
        info_buffers = None if self._info is None else self._info.buffers
        w = int(workers)
        edges = [round(j * n / w) for j in range(w + 1)]
        slices = [(edges[j], edges[j + 1]) for j in range(w)]
        self._sizes = [hi - lo for lo, hi in slices]
        if inline:
            lo, hi = slices[0]
            self._local = YachtVectorEnv(hi - lo, sc, **settings)
            self._local_views = _views(buffers, lo, hi)
            if self._info is not None:
                self._local._info_sink = partial(self._info.write, lo)
        self._remote = slices[1:] if inline else slices
        self._slices = slices
        self.closed = False
        try:
            for lo, hi in self._remote:
                link = make_link(handoff, ctx, self.spin)
                proc = ctx.Process(target=_worker, daemon=True, args=(
                    link, lo, hi, n, sc, settings, buffers, info_buffers))
                proc.start()
                link.started()
                self._links.append(link)
                self._procs.append(proc)
            self._collect(range(len(self._links)))
        except BaseException:
            self._broken = True
            self.close()
            raise

    # ------------------------------------------------------------------ hand-off
    def _collect(self, active: Any) -> list[Any]:
        """The replies of the workers ``active`` (their payloads; None: in shared memory)."""
        out, errors = [], []
        for j in active:
            try:
                code, data = self._links[j].wait(self._procs[j], j, self.timeout)
            except BaseException:
                self._broken = True
                raise
            if code == _ERROR:
                errors.append(data)
            out.append(data)
        if errors:
            raise RuntimeError("a worker failed:\n" + "\n".join(errors))
        return out

    def _usable(self) -> None:
        if self._broken:
            raise RuntimeError("a worker did not answer or was lost: close() this env")

    # ------------------------------------------------------------------ episodes
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """As :meth:`YachtVectorEnv.reset` (boat ``i`` of an int seed ``s`` sails ``s + i``)."""
        self._usable()
        seeds, mask, options = reset_arguments(self.num_envs, seed, options)
        requests = []
        for j, (lo, hi) in enumerate(self._slices):
            opts = dict(options)
            if mask is not None:
                if not mask[lo:hi].any():
                    continue
                opts["reset_mask"] = mask[lo:hi].copy()
            requests.append((j, (seeds[lo:hi], opts or None)))
        offset = int(self.inline)
        active = [j - offset for j, _ in requests if j >= offset]
        for j, request in requests:
            if j >= offset:
                self._links[j - offset].send(_RESET, request)
        parts: list[dict[str, Any]] = [{} for _ in self._slices]
        local_error = None
        if requests and requests[0][0] == 0 and self._local is not None:
            try:
                obs, parts[0] = self._local.reset(seed=requests[0][1][0],
                                                  options=requests[0][1][1])
                self._local_views["obs"][:] = obs
            except Exception as exc:  # noqa: BLE001  (raised once the workers answered)
                local_error = exc
        for j, data in zip(active, self._collect(active), strict=True):
            parts[j + offset] = data
        if local_error is not None:
            raise local_error
        return self._arrays["obs"].copy(), _merge(parts, self._sizes)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Step every batch at once; the boats' results in order."""
        self._usable()
        arr = self._arrays
        a = arr["actions"]
        a[:] = np.asarray(actions).reshape(a.shape)
        links = self._links
        for link in links:
            link.send(_STEP)
        local_info, local_error = None, None
        if self._local is not None:
            v = self._local_views
            try:
                local_info = _store(v, self._local.step(v["actions"]))
            except Exception as exc:  # noqa: BLE001  (raised once the workers answered)
                local_error = exc
        replies = self._collect(range(len(links)))
        if local_error is not None:
            raise local_error
        return (arr["obs"].copy(), arr["rewards"].copy(), arr["terminated"].copy(),
                arr["truncated"].copy(), self._step_info(local_info, replies))

    def _step_info(self, local_info: dict[str, Any] | None, replies: list[Any]
                   ) -> dict[str, Any]:
        """The step's info: from shared memory when every batch's is there, else merged."""
        shared = self._info
        if local_info is not None:  # None: written to the shared info already
            hi = self._sizes[0]
            if shared is not None and shared.put(local_info, 0, hi):
                local_info = None
        parts = ([local_info] if self._local is not None else []) + replies
        if all(p is None for p in parts) and shared is not None:
            return shared.get()
        out = []
        for (lo, hi), part in zip(self._slices, parts, strict=True):
            out.append(part if part is not None else shared.get(lo, hi))  # type: ignore
        return _merge(out, self._sizes)

    # ------------------------------------------------------------------ misc
    @property
    def worker_pids(self) -> list[int]:
        """The process ids of the worker processes (not the caller's)."""
        return [p.pid for p in self._procs]

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the workers: a close command each, then ``terminate`` for any still alive.

        A worker is terminated at once when the env is broken (a time-out or a lost
        worker), else when it has not ended within 5 s (or ``timeout``, if shorter).
        """
        wait = min(self.timeout, 5.0)
        for j, (link, proc) in enumerate(zip(self._links, self._procs, strict=True)):
            if self._broken or proc.exitcode is not None:
                continue
            try:
                link.send(_CLOSE)
                link.wait(proc, j, wait)
            except (OSError, EOFError, TimeoutError, RuntimeError):
                pass
        for proc in self._procs:
            if not self._broken:
                proc.join(timeout=wait)
            if proc.is_alive():
                proc.terminate()
            proc.join(timeout=wait)
        for link in self._links:
            link.close()
        if self._local is not None:
            self._local.close()
