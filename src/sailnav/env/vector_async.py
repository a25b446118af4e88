"""``YachtAsyncVectorEnv``: the boats split over worker processes, a batch per worker.

Each worker holds a :class:`~sailnav.env.vector.YachtVectorEnv` of its share of the boats
(boats ``0 .. n/w - 1`` on the first worker, and so on), so the inter-process cost is paid
once per worker and step, not once per boat. Actions, observations, rewards and the
terminated and truncated flags travel through shared memory; a step sends one short
command to every worker and receives its info dict (the lean info: five arrays of its
boats). Boat ``i`` sails exactly what boat ``i`` of one ``YachtVectorEnv`` of all the boats
sails (the same seeds, the same autoreset). See ``docs/env.md``.
"""

from __future__ import annotations

import multiprocessing as mp
import traceback
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sailnav.env.vector import (
    MAX_ENVS,
    YachtVectorEnv,
    _autoreset_mode,
    check_count,
    reset_arguments,
)
from sailnav.env.yacht_env import resolve_scenario

__all__ = ["YachtAsyncVectorEnv"]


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


def _worker(conn: Connection, lo: int, hi: int, scenario: Any, settings: dict[str, Any],
            buffers: dict[str, tuple[Any, tuple[int, ...], str]]) -> None:
    """Step the boats ``lo .. hi - 1`` on command; results into the shared buffers."""
    try:
        env = YachtVectorEnv(hi - lo, scenario, **settings)
        v = _views(buffers, lo, hi)
        conn.send(("ready", None))
    except Exception:  # noqa: BLE001  (reported to the parent, which raises)
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        command, data = conn.recv()
        try:
            if command == "step":
                obs, rew, term, trunc, info = env.step(v["actions"])
                v["obs"][:], v["rewards"][:] = obs, rew
                v["terminated"][:], v["truncated"][:] = term, trunc
                conn.send(("ok", info))
            elif command == "reset":
                obs, info = env.reset(seed=data[0], options=data[1])
                v["obs"][:] = obs
                conn.send(("ok", info))
            elif command == "close":
                env.close()
                conn.send(("ok", None))
                return
        except Exception:  # noqa: BLE001
            conn.send(("error", traceback.format_exc()))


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


class YachtAsyncVectorEnv(VectorEnv):
    """``num_envs`` boats split over ``workers`` processes, each stepping its batch.

    Parameters
    ----------
    num_envs
        Number of boats (``workers`` to :data:`~sailnav.env.vector.MAX_ENVS`).
    scenario
        As :class:`~sailnav.env.yacht_env.YachtEnv`.
    workers
        Number of worker processes (1 to ``num_envs``); the boats are split into
        contiguous batches as equal as possible.
    context
        The ``multiprocessing`` start method (default: the platform's).
    autoreset_mode, **settings
        As :class:`~sailnav.env.vector.YachtVectorEnv` (``expert_info`` defaults to
        ``False``).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 2, scenario: Any = "tacking_deterministic", *,
                 workers: int = 2, context: str | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **settings: Any):
        check_count("num_envs", num_envs, MAX_ENVS, str(MAX_ENVS))
        check_count("workers", workers, int(num_envs), f"num_envs ({num_envs})")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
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
        w = int(workers)
        edges = [round(j * n / w) for j in range(w + 1)]
        self._slices = [(edges[j], edges[j + 1]) for j in range(w)]
        self._sizes = [hi - lo for lo, hi in self._slices]
        self._conns: list[Connection] = []
        self._procs: list[Any] = []
        for lo, hi in self._slices:
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, lo, hi, sc, settings, buffers),
                               daemon=True)
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)
        try:
            self._gather()
        except BaseException:
            for proc in self._procs:
                proc.terminate()
            raise
        self.closed = False

    def _gather(self) -> list[Any]:
        out, errors = [], []
        for conn in self._conns:
            status, data = conn.recv()
            if status == "error":
                errors.append(data)
            out.append(data)
        if errors:
            raise RuntimeError("a worker failed:\n" + "\n".join(errors))
        return out

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """As :meth:`YachtVectorEnv.reset` (boat ``i`` of an int seed ``s`` sails ``s + i``)."""
        seeds, mask, options = reset_arguments(self.num_envs, seed, options)
        active = []
        for j, (lo, hi) in enumerate(self._slices):
            opts = dict(options)
            if mask is not None:
                if not mask[lo:hi].any():
                    continue
                opts["reset_mask"] = mask[lo:hi].copy()
            self._conns[j].send(("reset", (seeds[lo:hi], opts or None)))
            active.append(j)
        infos = self._collect(active)
        return self._arrays["obs"].copy(), infos

    def _collect(self, active: list[int]) -> dict[str, Any]:
        parts: list[dict[str, Any]] = [{} for _ in self._slices]
        errors = []
        for j in active:
            status, data = self._conns[j].recv()
            if status == "error":
                errors.append(data)
            else:
                parts[j] = data
        if errors:
            raise RuntimeError("a worker failed:\n" + "\n".join(errors))
        return _merge(parts, self._sizes)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Step every worker's batch at once; the boats' results in order."""
        a = self._arrays["actions"]
        a[:] = np.asarray(actions).reshape(a.shape)
        for conn in self._conns:
            conn.send(("step", None))
        infos = self._collect(list(range(len(self._conns))))
        arr = self._arrays
        return (arr["obs"].copy(), arr["rewards"].copy(), arr["terminated"].copy(),
                arr["truncated"].copy(), infos)

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the workers."""
        for conn in self._conns:
            try:
                conn.send(("close", None))
                conn.recv()
            except (BrokenPipeError, EOFError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
        for conn in self._conns:
            conn.close()
