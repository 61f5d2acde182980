"""Simulated missions from the command line and from Python: run, eval (with resume), demo."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

import ubnav
from ubnav.missions import evaluate, parse_target, parse_targets, run_mission
from ubnav.outcomes import SUMMARISED

REQUIRED = {"outcome", "flight_time", "discounted_return", "steps", "records", "trajectory", "events", "timing"}


def ubnav_cli(*args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ubnav", *args], capture_output=True, text=True, timeout=timeout)


def without_timing(record: dict) -> dict:
    return {k: v for k, v in record.items() if k != "timing"}


def test_demo_flies_the_paper_scenario(tmp_path: Path):
    out = ubnav_cli("demo", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert "detected after" in " ".join(out.stdout.split())
    record = json.loads((tmp_path / "mission.json").read_text())
    assert REQUIRED <= record.keys()
    assert record["outcome"] == "detected" and record["scenario"] == "paper-five-obstacles"
    # Table 3 (simulation): 14 s to the target at (5.0, 6.0); same order of magnitude here.
    assert 5.0 < record["flight_time"] < 40.0


def test_run_writes_a_reproducible_record(tmp_path: Path):
    args = ["run", "paper-four-obstacles-tags", "--simulations", "600", "--seed", "4"]
    a = ubnav_cli(*args, "--out", str(tmp_path / "a"))
    b = ubnav_cli(*args, "--out", str(tmp_path / "b"))
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    ra = json.loads((tmp_path / "a" / "mission.json").read_text())
    rb = json.loads((tmp_path / "b" / "mission.json").read_text())
    assert without_timing(ra) == without_timing(rb)
    assert ra["outcome"] in {"detected", "collision", "out_of_region", "timeout"}
    step = ra["records"][0]
    assert {"action", "observation", "reward", "true_pose", "estimated_pose", "belief", "planner"} <= step.keys()
    assert len(step["belief"]["uav"]) == len(step["belief"]["target"]) > 0


def test_run_rejects_bad_targets(tmp_path: Path):
    out = ubnav_cli("run", "paper-five-obstacles", "--target", "1,2", "--out", str(tmp_path))
    assert out.returncode == 2 and "X,Y,Z" in out.stderr and "Traceback" not in out.stderr
    out = ubnav_cli("run", "paper-five-obstacles", "--target", "50,2,0.1", "--simulations", "10", "--out", str(tmp_path))
    assert out.returncode == 2 and "target: [50.0, 2.0, 0.1] lies outside the flying region" in " ".join(out.stderr.split())


def test_the_outcome_table_has_every_outcome_the_core_records():
    from ubnav.logs.record import mission_record_schema
    from ubnav.outcomes import OUTCOMES

    variants = mission_record_schema()["$defs"]["Outcome"]["oneOf"]
    recorded = [name for v in variants for name in v.get("enum", [v.get("const")])]
    assert sorted(k.outcome for k in OUTCOMES) == sorted(recorded)


def test_eval_summarises_and_resumes(tmp_path: Path):
    scenario = ubnav.load_scenario("paper-five-obstacles")
    targets = [(5.0, 1.0, 0.15)]
    rows = evaluate(scenario, solvers=["pomcp"], targets=targets, runs=3, out_dir=tmp_path, jobs=2, simulations=800)
    assert len(rows) == 1
    row = rows[0]
    assert row["runs"] == 3 and row["target"] == [5.0, 1.0, 0.15]
    assert abs(sum(row[k.rate] for k in SUMMARISED) - 1.0) < 1e-12
    assert row["success_rate"] == 1.0, "the target beside the start is always found"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary == rows
    header = (tmp_path / "summary.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["solver", "target", "runs", "success_rate"]
    # Interrupt: lose one run; the next evaluation flies only that one and agrees.
    runs = sorted((tmp_path / "runs").glob("*run*.json"))
    kept = {p: p.stat().st_mtime_ns for p in runs if "run001" not in p.name}
    (tmp_path / "runs" / "pomcp-target0-run001.json").unlink()
    again = evaluate(scenario, solvers=["pomcp"], targets=targets, runs=3, out_dir=tmp_path, jobs=1, simulations=800)
    assert again == rows
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())


def test_eval_command(tmp_path: Path):
    out = ubnav_cli("eval", "paper-five-obstacles", "--targets", "5,1,0.15", "--runs", "2", "--simulations", "500", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "summary.csv").exists()


def test_target_parsing():
    assert parse_target("1, 2.5,0.15") == (1.0, 2.5, 0.15)
    assert parse_targets("1,2,3;4,5,6") == [(1.0, 2.0, 3.0), (4.0, 5.0, 6.0)]
    with pytest.raises(ValueError, match="X,Y,Z"):
        parse_target("1,2")
    with pytest.raises(ValueError, match="numbers"):
        parse_target("a,b,c")


def test_mission_from_python_names_bad_solvers():
    with pytest.raises(ValueError, match="unknown solver"):
        run_mission(ubnav.load_scenario("paper-five-obstacles"), (5.0, 1.0, 0.15), solver="dqn")


def test_eval_refuses_to_resume_runs_made_with_other_settings(tmp_path: Path):
    # Reusing the runs of the first evaluation would silently mix two settings.
    scenario = ubnav.load_scenario("paper-five-obstacles")
    first = dict(solvers=["pomcp"], targets=[(5.0, 1.0, 0.15)], runs=1, out_dir=tmp_path, simulations=50)
    evaluate(scenario, **first)
    assert json.loads((tmp_path / "settings.json").read_text())["simulations"] == 50
    for change, words in (
        ({"simulations": 60}, "simulations 50 then, 60 now"),
        ({"seed": 3}, "seed 0 then, 3 now"),
        ({"targets": [(5.0, 1.5, 0.15)]}, "targets"),
    ):
        with pytest.raises(ValueError, match=f"holds runs made with other settings .*{words}.*choose another --out or delete"):
            evaluate(scenario, **(first | change))
    with pytest.raises(ValueError, match="another scenario"):
        evaluate(ubnav.load_scenario("paper-four-obstacles-tags"), **first)
    # More runs or another solver with the same settings resume.
    rows = evaluate(scenario, **(first | {"runs": 2, "solvers": ["pomcp", "abt"]}))
    assert [r["runs"] for r in rows] == [2, 2]


def test_eval_names_a_damaged_run_file(tmp_path: Path):
    scenario = ubnav.load_scenario("paper-five-obstacles")
    kw = dict(solvers=["pomcp"], targets=[(5.0, 1.0, 0.15)], runs=1, out_dir=tmp_path, simulations=50)
    evaluate(scenario, **kw)
    run = tmp_path / "runs" / "pomcp-target0-run000.json"
    run.write_text("garbage{")
    with pytest.raises(ValueError, match=f"{run}: the run record is not valid JSON"):
        evaluate(scenario, **kw)
    run.write_text('{"outcome": "detected"}')
    with pytest.raises(ValueError, match="damaged run record .*'flight_time'.*delete the file"):
        evaluate(scenario, **kw)
    # The CLI prints it as one line.
    out = ubnav_cli("eval", "paper-five-obstacles", "--targets", "5,1,0.15", "--runs", "1", "--simulations", "50", "--no-report", "--out", str(tmp_path))
    assert out.returncode == 2 and "damaged run record" in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_evaluate_refuses_empty_or_repeated_lists(tmp_path: Path):
    scenario = ubnav.load_scenario("paper-five-obstacles")
    kw = dict(runs=1, out_dir=tmp_path, simulations=10)
    with pytest.raises(ValueError, match="solvers must list at least one entry"):
        evaluate(scenario, solvers=[], targets=[(5.0, 1.0, 0.15)], **kw)
    with pytest.raises(ValueError, match="solvers names pomcp twice"):
        evaluate(scenario, solvers=["pomcp", "pomcp"], targets=[(5.0, 1.0, 0.15)], **kw)
    with pytest.raises(ValueError, match="targets names"):
        evaluate(scenario, solvers=["pomcp"], targets=[(5.0, 1.0, 0.15), [5.0, 1.0, 0.15]], **kw)
    assert not (tmp_path / "runs").exists()


def _restore_sigint():
    """The child Python installs its KeyboardInterrupt handler only if SIGINT is not ignored,
    as it is under a CI shell's background job."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_an_interrupted_eval_keeps_its_runs_and_can_be_reported(tmp_path: Path):
    import signal
    import time

    out = tmp_path / "ev"
    cmd = [sys.executable, "-m", "ubnav", "eval", "paper-five-obstacles", "--targets", "5,1,0.15", "--runs", "40", "--simulations", "100", "--no-report", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_restore_sigint)
    runs = out / "runs"
    deadline = time.monotonic() + 240
    while len([p for p in runs.glob("*-run*.json") if ".mission." not in p.name]) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and f"ubnav report {out}" in stderr
    kept = [p for p in runs.glob("*-run*.json") if ".mission." not in p.name]
    assert 2 <= len(kept) < 40
    rows = json.loads((out / "summary.json").read_text())
    assert [r["runs"] for r in rows] == [len(kept)]
    report = ubnav_cli("report", str(out), "--animation", "none")
    assert report.returncode == 0, report.stderr
    assert (out / "report" / "report.html").exists()
    # The same command resumes and flies only what is missing.
    resumed = ubnav_cli(*cmd[3:5], "--targets", "5,1,0.15", "--runs", str(len(kept) + 1), "--simulations", "100", "--no-report", "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads((out / "summary.json").read_text())[0]["runs"] == len(kept) + 1


def test_a_resume_with_fewer_solvers_keeps_the_others_rows(tmp_path: Path):
    scenario = ubnav.load_scenario("paper-five-obstacles")
    targets = [(5.0, 1.0, 0.15)]
    both = evaluate(scenario, solvers=["pomcp", "abt"], targets=targets, runs=2, out_dir=tmp_path, simulations=200)
    again = evaluate(scenario, solvers=["pomcp"], targets=targets, runs=2, out_dir=tmp_path, simulations=200)
    assert [r["solver"] for r in again] == ["pomcp", "abt"]
    assert again == both
    assert [r["solver"] for r in json.loads((tmp_path / "summary.json").read_text())] == ["pomcp", "abt"]
