"""Studies under hostile conditions: killed drivers, hanging runs, bad schedulers, bad
outputs, exit codes and strict JSON."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from sailnav.errors import ConfigError
from sailnav.exitcodes import ExitCode
from sailnav.study import study as study_mod
from sailnav.study.cli import study_main
from sailnav.study.executors import (
    LocalPool,
    RunTimedOut,
    SerialPool,
    TimeLimitReached,
    check_scheduler_address,
)
from sailnav.study.spec import build_study, load_study, validate_study_mapping
from sailnav.study.study import run_study

DATA = Path(__file__).parent / "data"
SRC = Path(__file__).parents[1] / "src"

STUDY = f"""
name = "hard"
seed = 3
n_seeds = 2
scenarios = [{{ path = "{DATA / 'tiny_scenario.toml'}", overrides = {{ duration = 2.0 }} }}]
[[controllers]]
kind = "los"
[output]
keep = ["x", "y"]
figures = false
[statistics]
bootstrap = 100
"""


def _file(tmp_path: Path, text: str = STUDY, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _strict_json(text: str):  # noqa: ANN202
    def bad(name: str):  # noqa: ANN202
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=bad)


# ------------------------------------------------------------------ orphaned workers
DRIVER = """
import sys, time
from sailnav.study.executors import LocalPool
if __name__ == "__main__":
    print("ready", flush=True)
    for _ in LocalPool(workers=2, context=sys.argv[1]).map_unordered(time.sleep, [3600, 3600]):
        pass
"""


def _workers_of(proc: psutil.Process) -> list[psutil.Process]:
    kids = []
    for p in proc.children(recursive=True):
        try:
            cmd = " ".join(p.cmdline())
        except psutil.Error:
            continue
        if "resource_tracker" in cmd or ("forkserver" in cmd and p.ppid() == proc.pid):
            continue  # multiprocessing's helpers, not workers
        kids.append(p)
    return kids


def _gone(p: psutil.Process) -> bool:
    try:
        return p.status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


@pytest.mark.parametrize(("context", "sig", "pdeathsig"), [
    ("spawn", signal.SIGKILL, True), ("forkserver", signal.SIGKILL, True),
    ("spawn", signal.SIGKILL, False),  # the portable watchdog thread alone
    ("spawn", signal.SIGTERM, True)])
def test_workers_exit_when_the_driver_dies(tmp_path, context, sig, pdeathsig):
    script = _file(tmp_path, DRIVER, "driver.py")
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    if not pdeathsig:
        env["SAILNAV_WORKER_PDEATHSIG"] = "0"
    proc = subprocess.Popen([sys.executable, str(script), context], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    driver = psutil.Process(proc.pid)
    workers: list[psutil.Process] = []
    try:
        assert proc.stdout.readline().strip() == b"ready"
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60 and len(workers) < 2:
            time.sleep(0.2)
            workers = _workers_of(driver)
        assert len(workers) == 2
        time.sleep(1.5)  # the workers are inside their (endless) tasks
        os.kill(proc.pid, sig)
        t_kill = time.monotonic()
        proc.wait(timeout=10)
        while time.monotonic() - t_kill < 10 and not all(_gone(w) for w in workers):
            time.sleep(0.05)
        elapsed = time.monotonic() - t_kill
        print(f"{context} {sig.name} (PDEATHSIG {pdeathsig}): every worker gone "
              f"{elapsed:.2f} s after the signal")
        assert all(_gone(w) for w in workers)
        assert elapsed <= 5.0
    finally:
        for w in workers:  # the test's own processes, by pid
            if not _gone(w):
                w.kill()
        if proc.poll() is None:
            proc.kill()
        proc.stdout.close()


# ------------------------------------------------------------------ time limits
def test_local_pool_times_out_a_hanging_run_and_replaces_its_worker():
    t0 = time.monotonic()
    out = list(LocalPool(workers=1).map_unordered(time.sleep, [0.0, 3600.0, 0.0, 0.0],
                                                  timeout=1.5))
    elapsed = time.monotonic() - t0
    assert len(out) == 4
    errs = {t: e for t, _, e in out if e is not None}
    assert list(errs) == [3600.0]
    assert isinstance(errs[3600.0], RunTimedOut)
    assert "1.5 s" in str(errs[3600.0])
    assert elapsed < 30


def test_local_pool_reports_a_dead_worker():
    out = list(LocalPool(workers=1, max_retries=0).map_unordered(os._exit, [3]))
    (_, _, err), = out
    assert err is not None and "died" in str(err) and "exit code 3" in str(err)


def test_serial_pool_times_out_a_hanging_run():
    t0 = time.monotonic()
    out = list(SerialPool().map_unordered(time.sleep, [3600.0, 0.0], timeout=0.5))
    assert time.monotonic() - t0 < 5
    assert isinstance(out[0][2], RunTimedOut) and out[1][2] is None


def test_pool_time_limit_stops_the_study():
    gen = LocalPool(workers=1).map_unordered(time.sleep, [0.0, 3600.0, 0.0],
                                             deadline=time.monotonic() + 3.0)
    got = []
    with pytest.raises(TimeLimitReached):
        for o in gen:
            got.append(o)
    assert [t for t, _, _ in got] == [0.0]


def test_dask_pool_times_out_a_hanging_run():
    from distributed import LocalCluster

    from sailnav.study.executors import DaskPool

    with LocalCluster(processes=True, n_workers=1, threads_per_worker=1,
                      dashboard_address=None) as cluster:
        pool = DaskPool(address=cluster.scheduler_address)
        try:
            t0 = time.monotonic()
            out = list(pool.map_unordered(time.sleep, [0.0, 3600.0, 0.0], timeout=2.0))
            elapsed = time.monotonic() - t0
        finally:
            pool.close()
    errs = {t: e for t, _, e in out if e is not None}
    assert len(out) == 3 and list(errs) == [3600.0]
    assert isinstance(errs[3600.0], RunTimedOut)
    assert elapsed < 60  # the restarted worker ran the last task


def _hang_first(real):  # noqa: ANN001, ANN202
    def fn(task):  # noqa: ANN001, ANN202
        if task.seed_index == 0:
            time.sleep(3600)
        return real(task)
    return fn


def test_study_with_a_hanging_run_finishes_with_it_timed_out(tmp_path, monkeypatch, capsys):
    p = _file(tmp_path, STUDY + "[execution]\nrun_timeout = 1.0\n")
    monkeypatch.setattr(study_mod, "execute_run", _hang_first(study_mod.execute_run))
    out = tmp_path / "o"
    t0 = time.monotonic()
    code = study_main([str(p), "--workers", "0", "--out", str(out), "--no-progress"])
    assert time.monotonic() - t0 < 60
    assert code == ExitCode.ABNORMAL
    err = capsys.readouterr().err
    assert "timed out" in err
    recs = [_strict_json(f.read_text()) for f in sorted((out / "runs").glob("*.json"))]
    assert sorted(r["status"] for r in recs) == ["completed", "timed_out"]
    hung = next(r for r in recs if r["status"] == "timed_out")
    assert hung["seed_index"] == 0 and "1 s" in hung["error"]
    import xarray as xr

    with xr.open_dataset(out / "ensemble.nc") as ds:
        assert sorted(ds.status.values) == ["completed", "timed_out"]


def test_default_run_timeout_follows_the_duration():
    st = load_study(_file(Path(os.environ.get("TMPDIR", "/tmp")), STUDY, "rt_default.toml"))
    assert [t.timeout for t in st.tasks()] == [300.0 + 10 * 2.0] * 2


def test_whole_study_time_limit_exits_1_and_says_how_to_resume(tmp_path, monkeypatch,
                                                                capsys):
    p = _file(tmp_path)
    monkeypatch.setattr(study_mod, "execute_run", _hang_first(study_mod.execute_run))
    code = study_main([str(p), "--workers", "0", "--out", str(tmp_path / "o"),
                       "--no-progress", "--time-limit", "1"])
    assert code == ExitCode.ABNORMAL
    err = capsys.readouterr().err
    assert "time limit" in err and "rerun" in err


# ------------------------------------------------------------------ schedulers
@pytest.mark.parametrize("address", ["http://127.0.0.1:8786", "tcp://127.0.0.1:99999",
                                     "tcp://127.0.0.1:0", "tcp://:8786", "tcp://host:port",
                                     "", "tcp://127.0.0.1:8786/x"])
def test_malformed_scheduler_address_is_bad_input(tmp_path, capsys, address):
    with pytest.raises(ValueError, match="scheduler"):
        check_scheduler_address(address)
    code = study_main([str(_file(tmp_path)), "--scheduler", address, "--out",
                       str(tmp_path / "o")])
    assert code == ExitCode.BAD_INPUT
    err = capsys.readouterr().err
    assert "Traceback" not in err and "--scheduler" in err
    assert not (tmp_path / "o").exists()


def test_good_scheduler_addresses():
    assert check_scheduler_address("tcp://10.0.0.5:8786") == "tcp://10.0.0.5:8786"
    assert check_scheduler_address("10.0.0.5:8786") == "tcp://10.0.0.5:8786"
    assert check_scheduler_address("tls://[::1]:8786") == "tls://[::1]:8786"
    assert check_scheduler_address("inproc://10.0.0.5/123/abc") == "inproc://10.0.0.5/123/abc"


def test_unreachable_scheduler_fails_fast_and_clearly(tmp_path, capsys):
    t0 = time.monotonic()
    code = study_main([str(_file(tmp_path)), "--scheduler", "tcp://127.0.0.1:1",
                       "--connect-timeout", "3", "--out", str(tmp_path / "o")])
    assert time.monotonic() - t0 < 10
    assert code == ExitCode.ABNORMAL
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "tcp://127.0.0.1:1" in err and "127.0.0.1:1" in err


# ------------------------------------------------------------------ exit codes, warnings
def test_exit_0_when_every_run_executed_and_records_are_strict_json(tmp_path, capsys):
    out = tmp_path / "o"
    assert study_main([str(_file(tmp_path)), "--workers", "0", "--out", str(out),
                       "--no-progress"]) == ExitCode.OK
    texts = [f.read_text() for f in (out / "runs").glob("*.json")]
    assert len(texts) == 2
    for t in texts:
        rec = _strict_json(t)
        assert rec["metrics"]["arrival_time"] is None  # 2 s: never arrives (NaN -> null)
    _strict_json((out / "study.json").read_text())
    # Records keep loading on resume (nothing reruns), and null reads back as NaN.
    res = run_study(load_study(tmp_path / "s.toml"), out, executor=_NoRun(), progress=False)
    import numpy as np

    assert np.isnan(res.metric("tiny", "los", "arrival_time")).all()


class _NoRun:
    n_workers = 1
    description = "none"

    def map_unordered(self, fn, tasks, **kw):  # noqa: ANN001, ANN003, ANN201, D102
        if list(tasks):
            raise AssertionError("a finished run was rerun")
        return iter(())

    def close(self) -> None:  # noqa: D102
        pass


def test_old_records_with_nan_still_load(tmp_path):
    st = load_study(_file(tmp_path))
    out = tmp_path / "o"
    run_study(st, out, executor=SerialPool(), progress=False)
    for f in (out / "runs").glob("*.json"):  # as older versions wrote them
        rec = json.loads(f.read_text())
        rec["metrics"]["arrival_time"] = float("nan")
        f.write_text(json.dumps(rec))
    res = run_study(st, out, executor=_NoRun(), progress=False)
    assert res.ensemble.sizes["run"] == 2


def test_raising_run_gives_exit_1(tmp_path, monkeypatch, capsys):
    def boom(task):  # noqa: ANN001, ANN202
        return {"record": study_mod._error_record(task, RuntimeError("boom")), "dataset": None}

    monkeypatch.setattr(study_mod, "execute_run", boom)
    code = study_main([str(_file(tmp_path)), "--workers", "0", "--out", str(tmp_path / "o"),
                       "--no-progress"])
    assert code == ExitCode.ABNORMAL
    assert "raised" in capsys.readouterr().err


def test_fallback_share_warning(tmp_path, monkeypatch, capsys):
    real = study_mod.execute_run

    def falls_back(task):  # noqa: ANN001, ANN202
        res = real(task)
        if task.seed_index == 1:
            res["record"]["metrics"]["fallback_share"] = 0.9
        return res

    monkeypatch.setattr(study_mod, "execute_run", falls_back)
    code = study_main([str(_file(tmp_path)), "--workers", "0", "--out", str(tmp_path / "o"),
                       "--no-progress"])
    assert code == ExitCode.OK
    err = capsys.readouterr().err
    assert "WARNING" in err and "90 %" in err
    st = load_study(tmp_path / "s.toml")
    assert st.tasks()[1].run_id in err and st.tasks()[0].run_id not in err


def test_interrupt_gives_130(tmp_path, monkeypatch):
    def interrupt(task):  # noqa: ANN001, ANN202
        raise KeyboardInterrupt

    monkeypatch.setattr(study_mod, "execute_run", interrupt)
    assert study_main([str(_file(tmp_path)), "--workers", "0", "--out",
                       str(tmp_path / "o"), "--no-progress"]) == ExitCode.INTERRUPTED


def test_help_documents_the_exit_codes(capsys):
    with pytest.raises(SystemExit):
        study_main(["--help"])
    text = capsys.readouterr().out
    for word in ("exit", "130", "--time-limit", "--overwrite", "--connect-timeout"):
        assert word in text


# ------------------------------------------------------------------ study files, --out
@pytest.mark.parametrize(("old", "new", "key"), [
    ("seed = 3", "seed = 18446744073709551616", "seed"),
    ("n_seeds = 2", "n_seeds = true", "n_seeds"),
    ('name = "hard"', 'name = "' + "n" * 200 + '"', "name"),
    ("bootstrap = 100", "bootstrap = 100\nseed = 18446744073709551616", "statistics.seed"),
    ("figures = false", "figures = false\n[execution]\nrun_timeout = 0", "run_timeout"),
    ("figures = false", "figures = false\n[execution]\nrun_timeout = nan", "run_timeout"),
    ("figures = false", "figures = false\n[execution]\nrun_timeout = inf", "run_timeout"),
])
def test_study_keys_are_bounded(tmp_path, old, new, key):
    with pytest.raises(ConfigError) as exc:
        load_study(_file(tmp_path, STUDY.replace(old, new, 1)))
    assert key in str(exc.value)


def test_huge_ensemble_is_refused_before_running(tmp_path):
    text = STUDY.replace('keep = ["x", "y"]', 'keep = ["x", "y"]\ntime_step = 1e-9')
    with pytest.raises(ConfigError, match="output.time_step"):
        load_study(_file(tmp_path, text.replace("n_seeds = 2", "n_seeds = 100000")))


@pytest.mark.parametrize("argv", [["--workers", "100000"], ["--workers", "-1"],
                                  ["--seeds", "0"], ["--time-limit", "0"],
                                  ["--connect-timeout", "nan"], ["--time-limit", "inf"]])
def test_bad_flags_are_bad_input(tmp_path, capsys, argv):
    assert study_main([str(_file(tmp_path)), "--out", str(tmp_path / "o"), *argv]) == 2
    assert not (tmp_path / "o").exists()


def test_unwritable_out_is_reported_before_running(tmp_path, monkeypatch, capsys):
    def never(task):  # noqa: ANN001, ANN202
        raise AssertionError("a run started")

    monkeypatch.setattr(study_mod, "execute_run", never)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = study_main([str(_file(tmp_path)), "--workers", "0", "--out", str(blocker / "o"),
                       "--no-progress"])
    assert code == ExitCode.OUTPUT
    err = capsys.readouterr().err
    assert str(blocker / "o") in err and "Traceback" not in err


@pytest.mark.parametrize("out", ["", "a\0b"])
def test_empty_or_nul_out_is_an_output_error(tmp_path, monkeypatch, out):
    monkeypatch.chdir(tmp_path)
    assert study_main([str(_file(tmp_path)), "--out", out, "--workers", "0",
                       "--no-progress"]) == ExitCode.OUTPUT
    assert not (tmp_path / "runs").exists()


def test_another_study_in_the_same_out_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    st = load_study(_file(tmp_path))
    run_study(st, out, executor=SerialPool(), progress=False)
    before = {f.name: f.read_bytes() for f in (out / "runs").glob("*.json")}
    other = _file(tmp_path, STUDY.replace("duration = 2.0", "duration = 3.0"), "other.toml")
    code = study_main([str(other), "--workers", "0", "--out", str(out), "--no-progress"])
    assert code == ExitCode.BAD_INPUT
    err = capsys.readouterr().err
    assert "--overwrite" in err and "study.json" in err
    assert {f.name: f.read_bytes() for f in (out / "runs").glob("*.json")} == before
    # The same study (even with more seeds or other execution settings) resumes.
    more = _file(tmp_path, STUDY.replace("n_seeds = 2", "n_seeds = 3")
                 + "[execution]\nrun_timeout = 100\n", "more.toml")
    run_study(load_study(more), out, executor=SerialPool(), progress=False)
    assert code == ExitCode.BAD_INPUT
    assert study_main([str(other), "--workers", "0", "--out", str(out), "--no-progress",
                       "--overwrite"]) == ExitCode.OK


def test_run_study_api_refuses_another_study(tmp_path):
    out = tmp_path / "o"
    st = load_study(_file(tmp_path))
    run_study(st, out, executor=SerialPool(), progress=False)
    spec = validate_study_mapping({**st.spec.model_dump(mode="json"), "seed": 4}, "<t>")
    other = build_study(spec)
    with pytest.raises(ConfigError, match="overwrite"):
        run_study(other, out, executor=SerialPool(), progress=False)


def test_directory_or_binary_study_and_scenario_files_are_bad_input(tmp_path, capsys):
    binary = tmp_path / "bin.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    folder = tmp_path / "dir.toml"
    folder.mkdir()
    for bad in (binary, folder):
        assert study_main([str(bad), "--out", str(tmp_path / "o")]) == ExitCode.BAD_INPUT
        assert str(bad) in capsys.readouterr().err
        scen = _file(tmp_path, STUDY.replace(str(DATA / "tiny_scenario.toml"), str(bad)))
        assert study_main([str(scen), "--out", str(tmp_path / "o")]) == ExitCode.BAD_INPUT
        err = capsys.readouterr().err
        assert str(bad) in err and "scenarios.0" in err


def test_local_pool_study_records_timed_out_runs(tmp_path):
    st = load_study(_file(tmp_path, STUDY + "[execution]\nrun_timeout = 0.001\n"))
    res = run_study(st, tmp_path / "o", executor=LocalPool(workers=1), progress=False)
    assert list(res.ensemble.status.values) == ["timed_out", "timed_out"]
    assert res.counts_table().timed_out.sum() == 2
    assert "0.001 s" in str(res.ensemble.error.values[0])


SIGTERM_STUDY = """
name = "termme"
seed = 5
n_seeds = 24
scenarios = [{{ path = "{scenario}", overrides = {{ duration = 40.0 }} }}]
[[controllers]]
kind = "los"
[output]
figures = false
"""


def test_sigterm_of_the_cli_stops_its_workers_and_exits_130(tmp_path):
    study_file = _file(tmp_path, SIGTERM_STUDY.format(scenario=DATA / "tiny_scenario.toml"))
    runs = tmp_path / "out" / "runs"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen([sys.executable, "-m", "sailnav.study.cli", str(study_file),
                             "--workers", "2", "--out", str(tmp_path / "out"),
                             "--no-progress"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    driver = psutil.Process(proc.pid)
    workers: list[psutil.Process] = []
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 90 and proc.poll() is None:
            workers = _workers_of(driver) or workers
            if runs.exists() and len(list(runs.glob("*.json"))) >= 1:
                break
            time.sleep(0.05)
        assert proc.poll() is None and workers
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == ExitCode.INTERRUPTED
        assert b"interrupted" in proc.stderr.read()
        t_end = time.monotonic()
        while time.monotonic() - t_end < 5 and not all(_gone(w) for w in workers):
            time.sleep(0.05)
        assert all(_gone(w) for w in workers)
    finally:
        for w in workers:
            if not _gone(w):
                w.kill()
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()


@pytest.mark.parametrize("reply", [b"", b"\xff" * 64])  # silent, or not Dask
def test_a_peer_that_is_not_a_scheduler_is_unreachable(tmp_path, capsys, reply):
    import socket
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    port = srv.getsockname()[1]

    def serve() -> None:
        with contextlib.suppress(OSError):
            while True:
                conn, _ = srv.accept()
                conn.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    try:
        t0 = time.monotonic()
        code = study_main([str(_file(tmp_path)), "--scheduler", f"tcp://127.0.0.1:{port}",
                           "--connect-timeout", "2", "--out", str(tmp_path / "o")])
        assert time.monotonic() - t0 < 20
    finally:
        srv.close()
    assert code == ExitCode.ABNORMAL
    err = capsys.readouterr().err
    assert f"tcp://127.0.0.1:{port}" in err and "handshake" in err


# ------------------------------------------------------------------ fuzzing the study loader
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as hs  # noqa: E402

_BASE = {"name": "fz", "seed": 1, "n_seeds": 2,
         "scenarios": [{"path": str(DATA / "tiny_scenario.toml"),
                        "overrides": {"duration": 2.0}}],
         "controllers": [{"kind": "los", "los": {"corridor": 8.0}}],
         "pairs": None,
         "output": {"keep": ["x"], "time_step": 0.2, "figures": False},
         "statistics": {"bootstrap": 100, "confidence": 0.9, "seed": 0},
         "execution": {"run_timeout": 60.0}}
_PATHS = [("name",), ("seed",), ("n_seeds",), ("scenarios",), ("scenarios", 0),
          ("scenarios", 0, "path"), ("scenarios", 0, "name"), ("scenarios", 0, "overrides"),
          ("scenarios", 0, "overrides", "duration"), ("controllers",), ("controllers", 0),
          ("controllers", 0, "kind"), ("controllers", 0, "label"),
          ("controllers", 0, "los", "corridor"), ("controllers", 0, "nmpc"), ("pairs",),
          ("output", "keep"), ("output", "time_step"), ("output", "figures"),
          ("statistics", "bootstrap"), ("statistics", "confidence"), ("statistics", "seed"),
          ("execution", "run_timeout"), ("execution", "extra"), ("extra",)]
_VALUES = hs.one_of(
    hs.integers(min_value=-2**70, max_value=2**70), hs.booleans(),
    hs.floats(allow_nan=True, allow_infinity=True), hs.text(max_size=80),
    hs.sampled_from(["", "../x", "/", "é" * 70, "\x00", "los", "x", str(DATA)]),
    hs.lists(hs.one_of(hs.integers(), hs.text(max_size=5)), max_size=3),
    hs.dictionaries(hs.text(max_size=8), hs.integers(), max_size=2),
    hs.just([["los", "los"]]), hs.just([]), hs.just({}))


def _mutate(data: dict, path: tuple, value: object) -> None:
    cur = data
    for p in path[:-1]:
        nxt = cur[p] if (isinstance(cur, list) or p in cur) else None
        if not isinstance(nxt, dict | list):
            nxt = cur[p] = {}
        cur = nxt
    if isinstance(cur, list) and path[-1] >= len(cur):
        cur.append(value)
    else:
        cur[path[-1]] = value


def _check_mapping(changes: list) -> None:
    data = json.loads(json.dumps(_BASE))
    for path, value in changes:
        with contextlib.suppress(TypeError, KeyError, IndexError):
            _mutate(data, path, value)
    try:
        st = build_study(validate_study_mapping(data, "<fuzz>"), "<fuzz>")
    except ConfigError as exc:
        assert "<fuzz>" in str(exc)  # names the study file (and the key)
        return
    assert st.tasks()  # a study that loads can list its runs


_CHANGES = hs.lists(hs.tuples(hs.sampled_from(_PATHS), _VALUES), min_size=1, max_size=3)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_CHANGES)
def test_fuzzed_study_mappings_load_or_raise_config_error(changes):
    _check_mapping(changes)


@pytest.mark.slow
@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_CHANGES)
def test_fuzzed_study_mappings_many(changes):
    _check_mapping(changes)


@settings(max_examples=60, deadline=None)
@given(hs.binary(max_size=300), hs.integers(min_value=0, max_value=400))
def test_fuzzed_study_files_load_or_raise_config_error(blob, cut):
    text = STUDY.encode()
    p = Path(os.environ.get("TMPDIR", "/tmp")) / f"sailnav-fuzz-{os.getpid()}.toml"
    try:
        for content in (blob, text[:cut], text[:cut] + blob):
            p.write_bytes(content)
            try:
                load_study(p)
            except ConfigError as exc:
                assert str(p) in str(exc)
    finally:
        p.unlink(missing_ok=True)


def test_cli_prints_the_cpu_throughput_of_the_runs_it_executed(tmp_path, capsys):
    out = tmp_path / "o"
    args = [str(_file(tmp_path)), "--workers", "0", "--out", str(out), "--no-progress"]
    assert study_main(args) == 0
    text = capsys.readouterr().out
    recs = [_strict_json(f.read_text()) for f in sorted((out / "runs").glob("*.json"))]
    cpu = sum(r["cpu"] for r in recs)
    line = next(ln for ln in text.splitlines() if "runs per CPU-second" in ln)
    assert f"{len(recs)} runs in {cpu:.1f} CPU s = {len(recs) / cpu:.3f} runs per" in line
    # The same call again reuses every record: nothing is executed, nothing is claimed.
    assert study_main(args) == 0
    assert "runs per CPU-second" not in capsys.readouterr().out
