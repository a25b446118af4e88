"""Outputs: files stay in their folder, carry the run's identity, are never silently replaced,
and a reader can tell a complete set from a partial one; exit codes say how a run ended."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from sailnav.cli import main
from sailnav.errors import ConfigError, OutputError, load_toml
from sailnav.exitcodes import ExitCode
from sailnav.io import RunFiles, atomic_write_text, dumps_json, ensure_writable, verify_manifest
from sailnav.io.atomic import sweep_stale_temporaries
from sailnav.study.closedloop import run
from sailnav.study.commands import scenario_path
from sailnav.study.result import RunResult
from sailnav.study.scenario import load_scenario

FAST = {"controller": {"kind": "baseline", "nmpc": {"jit": False}}}
SRC = scenario_path("side_wind_deterministic")


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


@pytest.fixture(scope="module")
def short():
    return load_scenario(SRC).with_changes(duration=1.0, **FAST)


@pytest.fixture(scope="module")
def short_run(short):
    return run(short)


def _scenario_file(tmp_path: Path, old: str, new: str, name: str = "sc.toml") -> Path:
    text = SRC.read_text()
    assert old in text
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1))
    return p


# ---------------------------------------------------------------- names and paths
@pytest.mark.parametrize("bad", ["../../escape/evil", "/tmp/evil", "a/b", "..", ".hidden",
                                 "x" * 200, "", "name with spaces", "caf\u00e9/x"])
def test_scenario_names_cannot_leave_the_output_folder(tmp_path, bad):
    p = _scenario_file(tmp_path, 'name = "side_wind_deterministic"', f"name = {bad!r}"
                       .replace("'", '"'))
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert str(p) in str(exc.value) and "'name'" in str(exc.value)


def test_relative_boat_path_is_read_from_the_scenario_folder(tmp_path, monkeypatch):
    from importlib import resources

    boat = resources.files("sailnav.model") / "data" / "xiao_jouffroy_12m.toml"
    (tmp_path / "boats").mkdir()
    (tmp_path / "boats" / "mine.toml").write_text(boat.read_text())
    p = _scenario_file(tmp_path, 'name = "side_wind_deterministic"',
                       'name = "mine"\nboat = "boats/mine.toml"')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario(p)
    assert Path(sc.boat) == tmp_path / "boats" / "mine.toml"


@pytest.mark.parametrize(("line", "key"), [('boat = "nowhere.toml"', "'boat'"),
                                           ('boat = "no_such_boat"', "'boat'")])
def test_missing_boat_is_reported_at_load_with_scenario_and_key(tmp_path, line, key):
    p = _scenario_file(tmp_path, 'name = "side_wind_deterministic"',
                       f'name = "x"\n{line}')
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert str(p) in str(exc.value) and key in str(exc.value)


def test_missing_planner_polar_is_reported_at_load(tmp_path):
    p = _scenario_file(tmp_path, "[planner]", '[planner]\npolar = "nowhere.pol"')
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert "'planner.polar'" in str(exc.value) and str(p) in str(exc.value)


@pytest.mark.parametrize("content", [b"\x00\xff\xfe binary", b"\xc3\x28 = 1", b""])
def test_binary_or_empty_toml_gives_config_error(tmp_path, content):
    p = tmp_path / "f.toml"
    p.write_bytes(content)
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert str(p) in str(exc.value)
    if not content:
        assert "missing required key" in str(exc.value) or "no goal" in str(exc.value)


def test_a_folder_instead_of_a_toml_file_gives_config_error(tmp_path):
    with pytest.raises(ConfigError, match="is a folder"):
        load_toml(tmp_path)


def test_seed_out_of_range_is_refused_before_computing(short):
    for seed in (-1, 2**64, 2**63):
        with pytest.raises(ConfigError, match="seed"):
            run(short, seed)


# ---------------------------------------------------------------- identity and manifest
def test_run_files_carry_the_identity_and_controllers_do_not_collide(tmp_path, short,
                                                                     short_run):
    other = run(short.with_changes(controller={"kind": "los"}))
    a = short_run.save(tmp_path)
    b = other.save(tmp_path)
    assert a["netcdf"] != b["netcdf"]
    assert "_baseline_seed" in a["netcdf"].name and "_los_seed" in b["netcdf"].name
    js = json.loads(a["json"].read_text())
    assert js["identity"]["controller"] == "baseline" and js["identity"]["seed"] == short_run.seed
    assert len(js["identity"]["config_hash"]) == 10
    # another setting, same controller and seed: another identity
    slower = run(short.with_changes(sim={"dt": 0.025}))
    assert slower.run_id != short_run.run_id


def test_a_complete_set_is_not_replaced_without_overwrite(tmp_path, short_run):
    first = short_run.save(tmp_path)
    before = first["netcdf"].read_bytes()
    with pytest.raises(OutputError, match="--overwrite"):
        short_run.save(tmp_path)
    assert first["netcdf"].read_bytes() == before
    again = short_run.save(tmp_path, overwrite=True)
    assert not verify_manifest(again["manifest"])


def test_manifest_tells_complete_from_partial_and_mixed(tmp_path, short_run):
    files = short_run.save(tmp_path)
    assert verify_manifest(files["manifest"]) == []
    assert RunResult.load(files["netcdf"]).seed == short_run.seed
    files["csv"].write_text("time,x\n0,1\n")  # a file of another run
    problems = verify_manifest(files["manifest"])
    assert problems and files["csv"].name in problems[0]
    with pytest.raises(ValueError, match="not a complete run set"):
        RunResult.load(files["netcdf"])
    files["manifest"].unlink()  # killed before the manifest: partial
    assert "no manifest" in verify_manifest(files["manifest"])[0]
    assert RunResult.load(files["netcdf"], verify=False).seed == short_run.seed


def test_replacing_a_set_removes_its_manifest_first(tmp_path, short_run, monkeypatch):
    files = short_run.save(tmp_path)

    def boom(self, path):
        raise KeyboardInterrupt

    monkeypatch.setattr(RunResult, "_write_csv", boom)
    with pytest.raises(KeyboardInterrupt):
        short_run.save(tmp_path, overwrite=True)
    assert not files["manifest"].exists()  # the mixed set reads as partial
    assert not list(tmp_path.glob(".*"))  # no temporary or lock file left


def test_a_second_writer_of_the_same_run_is_refused(tmp_path, short_run):
    files = short_run.output_files(tmp_path)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        tmp_path.mkdir(exist_ok=True)
        files.lock.write_text(f"{sleeper.pid}\n")
        with pytest.raises(OutputError, match="another process"):
            short_run.save(tmp_path)
    finally:
        sleeper.kill()
        sleeper.wait()
    files.lock.write_text(f"{_dead_pid()}\n")  # stale: its writer is gone
    assert not verify_manifest(short_run.save(tmp_path)["manifest"])


def test_failed_write_keeps_what_it_can_and_says_so(tmp_path, short_run, monkeypatch):
    def full(self, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(RunResult, "_write_netcdf", full)
    with pytest.raises(OutputError) as exc:
        short_run.save(tmp_path)
    assert "netcdf" in str(exc.value) and "No space left" in str(exc.value)
    assert {p.suffix for p in exc.value.kept} == {".csv", ".json"}
    assert all(p.exists() for p in exc.value.kept)
    assert not list(tmp_path.glob("*.manifest.json"))


def test_stale_temporaries_of_dead_writers_are_swept(tmp_path):
    stale = tmp_path / f".run.{_dead_pid()}.abc123.tmp"
    stale.write_text("half")
    mine = tmp_path / f".run.{os.getpid()}.def456.tmp"
    mine.write_text("in progress")
    atomic_write_text(tmp_path / "other.txt", "x")
    assert not stale.exists() and mine.exists()
    assert sweep_stale_temporaries(tmp_path) == []


def test_output_folder_is_checked_before_computing(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    for bad in (f, f / "sub"):
        with pytest.raises(OutputError, match="--out"):
            ensure_writable(bad)
    with pytest.raises(OutputError):
        RunFiles(f / "sub", "r").check()


def test_json_never_contains_nan(tmp_path, short_run):
    assert not np.isfinite(short_run.metrics["arrival_time"])
    files = short_run.save(tmp_path)

    def refuse(token):
        raise AssertionError(f"non-JSON constant {token}")

    for p in (files["json"], files["manifest"]):
        json.loads(p.read_text(), parse_constant=refuse)
    back = RunResult.load(files["netcdf"])
    assert np.isnan(back.metrics["arrival_time"])
    assert dumps_json({"a": float("inf"), "b": [np.nan, np.float32(1.5)]}) == \
        '{"a": null, "b": [null, 1.5]}'


# ---------------------------------------------------------------- exit codes
def test_exit_code_of_a_run_says_how_it_ended(short_run):
    assert short_run.exit_code() == ExitCode.OK
    capsized = RunResult(short_run.data, dict(short_run.metrics), [], short_run.scenario,
                         0, "capsized")
    assert capsized.exit_code() == ExitCode.ABNORMAL
    n = len(short_run.data.time) - 1
    failing = RunResult(short_run.data, {**short_run.metrics, "fallbacks": n}, [],
                        short_run.scenario, 0, "completed")
    assert failing.exit_code() == ExitCode.CONTROLLER
    assert any("fell back" in w for w in failing.warnings())


def test_cli_run_writes_refuses_a_rerun_and_overwrites_on_request(tmp_path, capsys):
    p = _scenario_file(tmp_path, "duration = 25.0", "duration = 1.0")
    out = tmp_path / "out"
    args = ["run", str(p), "--controller", "los", "--out", str(out), "--quiet"]
    assert main(args) == ExitCode.OK
    manifests = list(out.glob("*.manifest.json"))
    assert len(manifests) == 1 and not verify_manifest(manifests[0])
    assert main(args) == ExitCode.OUTPUT
    assert "--overwrite" in capsys.readouterr().err
    assert main([*args, "--overwrite"]) == ExitCode.OK


def test_cli_bad_input_and_unwritable_out_fail_before_computing(tmp_path, capsys):
    p = _scenario_file(tmp_path, "duration = 25.0", "duration = 1.0")
    f = tmp_path / "file"
    f.write_text("x")
    t0 = time.perf_counter()
    assert main(["run", str(p), "--out", str(f), "--quiet"]) == ExitCode.OUTPUT
    assert "not a folder" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["run", str(p), "--seed", str(2**64), "--quiet"])
    assert exc.value.code == 2
    assert main(["run", str(tmp_path / "none.toml"), "--quiet"]) == ExitCode.BAD_INPUT
    assert time.perf_counter() - t0 < 5.0  # nothing was simulated


def test_internal_errors_are_reported_without_a_traceback(monkeypatch, capsys):
    import sailnav.study.commands as commands

    def broken(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(commands, "demo", broken)
    monkeypatch.delenv("SAILNAV_DEBUG", raising=False)
    assert main(["demo", "--quiet"]) == ExitCode.INTERNAL
    err = capsys.readouterr().err
    assert "internal error: RuntimeError: boom" in err and "Traceback" not in err


def test_sigterm_during_code_generation_leaves_no_temporary_folder(tmp_path):
    code = textwrap.dedent("""
        import sys, time
        from sailnav.signals import terminate_as_interrupt
        from sailnav.control.compile import _build

        def generate(fname):
            open(fname, "w").write("int x;")
            print("generating", flush=True)
            time.sleep(60)

        try:
            with terminate_as_interrupt():
                _build("probe", generate, b"", ("-O0",))
        except KeyboardInterrupt:
            sys.exit(130)
    """)
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "generating"
    assert list(tmp_path.glob("sailnav-cg-*"))
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 130
    assert not list(tmp_path.glob("sailnav-cg-*"))


def test_build_folders_of_dead_processes_are_swept(tmp_path):
    from sailnav.control.compile import sweep_stale_build_folders

    dead = tmp_path / f"sailnav-cg-{_dead_pid()}-abc"
    live = tmp_path / f"sailnav-cg-{os.getpid()}-def"
    dead.mkdir()
    live.mkdir()
    assert sweep_stale_build_folders(tmp_path) == [dead]
    assert live.exists() and not dead.exists()


def test_nmpc_horizon_is_bounded(tmp_path):
    p = _scenario_file(tmp_path, "[controller.nmpc]", "[controller.nmpc]\nhorizon = 200")
    with pytest.raises(ConfigError, match="horizon"):
        load_scenario(p)


def test_demo_verdict_says_which_controller_did_better():
    from sailnav.study.commands import verdict

    aware = {"arrived": 1.0, "arrival_time": 40.0, "min_distance": 0.8, "final_distance": 9.7,
             "time_low_controllability": 0.0, "fallbacks": 0}
    base = {"arrived": 0.0, "arrival_time": float("nan"), "min_distance": 3.0,
            "final_distance": 8.2, "time_low_controllability": 0.0, "fallbacks": 2}
    lines = "\n".join(verdict(aware, base))
    assert "only the aware controller arrived" in lines
    assert "closest approach: aware better" in lines
    assert "distance at the end: baseline better" in lines
    assert "|AWA| < 30 deg: the same" in lines
    assert "time to arrival: not comparable" in lines


@pytest.mark.parametrize("argv", [["run", "x.toml", "--seed", "9" * 450],
                                  ["plan", "--reference", "9" * 450]])
def test_integers_too_large_for_a_float_are_bad_input(argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
