"""Sweeps (`ubnav sweep`, `ubnav.campaigns.sweep`) and the engine under them and `ubnav eval`:
the grid and its validation, results and report, resume, the same results from every runner,
and workers that die mid-campaign. Ray runs only on 127.0.0.1, inside a subprocess with a
time limit; without Ray those tests skip."""

import importlib.util
import json
import os
import secrets
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from ubnav.campaigns import grid, parse_set, sweep
from ubnav.engine import CampaignError, make_runner

HAS_RAY = importlib.util.find_spec("ray") is not None
needs_ray = pytest.mark.skipif(not HAS_RAY, reason='Ray is not installed (pip install ".[ray]"; CI installs it)')
TWO_TARGETS = [(5.0, 1.0, 0.15), (1.0, 3.0, 0.15)]
TINY = {"targets": TWO_TARGETS, "runs": 2, "simulations": 150}


def ubnav_cli(*args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ubnav", *args], capture_output=True, text=True, timeout=timeout)


def kept_results(out: Path) -> dict:
    """Every file a sweep kept per mission: the run summaries and the full records (outside
    their wall-clock timing)."""
    results = {}
    for path in sorted(out.glob("cells/*/runs/*.json")):
        data = json.loads(path.read_text())
        if path.name.endswith(".mission.json"):
            data.pop("timing")
        results[str(path.relative_to(out))] = data
    return results


def test_set_parsing():
    assert parse_set("rewards.move=0,-1,-2").values == (0, -1, -2)
    assert parse_set("rewards.discount=0.95:1.0:0.01").values == (0.95, 0.96, 0.97, 0.98, 0.99, 1.0)
    assert parse_set("runtime.time_limit=60:120:30").values == (60, 90, 120)
    assert parse_set('planner.rollout=preferred,"uniform"').values == ("preferred", "uniform")
    for bad, problem in [("rewards.discount", "KEY=V1"), ("=1,2", "KEY=V1"), ("rewards.move=1,,2", "empty value"), ("rewards.move=1:0:1", "START <= STOP"), ("rewards.move=0:1", "three numbers"), ("a..b=1", "dotted"), ("rewards.move=1,1", "value twice")]:
        with pytest.raises(ValueError, match=problem) as e:
            parse_set(bad)
        assert f"--set {bad!r}" in str(e.value)
    with pytest.raises(ValueError, match="same key"):
        grid([parse_set("rewards.move=1,2"), parse_set("rewards.move+rewards.collision=3")])


def test_every_cell_is_validated_before_anything_flies(tmp_path: Path):
    cases = [
        (["rewards.discout=0.9"], "--set rewards.discout=0.9: rewards.discout: unknown field `discout`, expected one of `detection`, `collision`"),
        (["rewardz.move=0.9"], "--set rewardz.move=0.9: rewardz.move: no such scenario key (the scenario has scenario, "),
        (["rewards.discount=0.97,1.5"], "--set rewards.discount=1.5"),
        (["obstacles.9.max=[1,1,1]"], "obstacles is a list of 5"),
        # A target inside the region for one value and outside for the other.
        (["region.max=[6.0, 7.5, 2.2],[4.0, 7.5, 2.2]"], "--set region.max=[4.0, 7.5, 2.2]"),
        # No horizon without discounting, unless the search depth is capped.
        (["rewards.discount=0.99,1.0"], "--set rewards.discount=1.0: planner.max_depth: must be set when rewards.discount is 1"),
        (["rewards.discount=0.99,1.0", "planner.max_depth=0,60"], "--set rewards.discount=0.99 --set planner.max_depth=0: planner.max_depth: must be 1 to 100000 steps, got 0"),
    ]
    for sets, message in cases:
        with pytest.raises(ValueError) as e:
            sweep("paper-five-obstacles", sets, out_dir=tmp_path / "s", **TINY)
        assert message in str(e.value)
        assert not list(tmp_path.glob("s/cells/*/runs/*.json"))
    # The discount is a field the core checks: the error names the field too.
    with pytest.raises(ValueError, match=r"rewards\.discount"):
        sweep("paper-five-obstacles", ["rewards.discount=1.5"], out_dir=tmp_path / "s", **TINY)


def test_sweep_results_report_and_resume(tmp_path: Path):
    out = tmp_path / "sw"
    args = ["sweep", "paper-five-obstacles", "--set", "rewards.collision+rewards.out_of_region=-10,-300", "--set", "rewards.move=-2,-20", "--targets", "5,1,0.15;1,3,0.15", "--runs", "2", "--simulations", "150", "--out", str(out)]
    first = ubnav_cli(*args)
    assert first.returncode == 0, first.stderr
    assert "recommended for pomcp: rewards.collision+rewards.out_of_region = " in first.stdout
    table = pd.read_parquet(out / "sweep.parquet")
    assert len(table) == 4 * 2  # cells × targets, one solver
    assert list(table.columns[:3]) == ["cell", "rewards.collision+rewards.out_of_region", "rewards.move"]
    assert {"success_rate", "collision_rate", "timeout_rate", "flight_time_mean", "flight_time_sd", "return_mean", "return_stderr"} <= set(table.columns)
    assert sorted(set(zip(table["rewards.collision+rewards.out_of_region"], table["rewards.move"]))) == [(-300, -20), (-300, -2), (-10, -20), (-10, -2)]
    assert (table["runs"] == 2).all()
    pd.testing.assert_frame_equal(pd.read_csv(out / "sweep.csv"), table, check_dtype=False)
    # Each cell's scenario holds its values.
    settings = json.loads((out / "cells" / "cell-001" / "settings.json").read_text())
    assert "collision = -10.0" in settings["scenario"] and "move = -20.0" in settings["scenario"]
    report = out / "report"
    assert (report / "outcomes-vs-rewards-move.png").stat().st_size > 10_000
    assert (report / "success-rewards-collision-rewards-out-of-region-rewards-move-pomcp.png").exists()
    assert "## Recommended setting" in (report / "sweep.md").read_text()
    # A resume with other settings is refused, naming what differs; with more runs it flies
    # only the missing ones.
    other = ubnav_cli(*[a if a != "rewards.move=-2,-20" else "rewards.move=-2,-5" for a in args])
    assert other.returncode == 2
    assert "other settings (parameters" in other.stderr and "-5" in other.stderr
    before = kept_results(out)
    more = ubnav_cli(*[a if a != "2" else "3" for a in args], "--no-report")
    assert more.returncode == 0, more.stderr
    after = kept_results(out)
    assert {k: after[k] for k in before} == before
    assert len(after) - len(before) == 4 * 2  # one more run per cell and target
    assert (pd.read_parquet(out / "sweep.parquet")["runs"] == 3).all()
    # `ubnav report` makes a sweep's report again, from its results.
    again = ubnav_cli("report", str(out), "--out", str(tmp_path / "again"))
    assert again.returncode == 0, again.stderr
    assert "recommended for pomcp" in again.stdout
    pooled = pd.read_csv(tmp_path / "again" / "results.csv")
    assert list(pooled["runs"]) == [6, 6, 6, 6]  # 3 runs of each of the 2 targets, per cell
    assert "## Recommended setting" in (tmp_path / "again" / "sweep.md").read_text()


def test_a_parameter_with_one_value_is_a_setting_of_the_sweep_not_a_dimension(tmp_path: Path):
    from ubnav.report.sweep import sweep_report

    sweep("paper-five-obstacles", ["rewards.move=-2,-5", "planner.max_depth=40"], out_dir=tmp_path / "s", targets=[(5.0, 1.0, 0.15)], runs=1, simulations=150)
    report = sweep_report(tmp_path / "s")
    assert [f.name for f in report.figures] == ["outcomes-vs-rewards-move.png"]
    page = report.page.read_text()
    assert "The same in every cell: planner.max_depth = 40." in page
    assert "| rewards.move | solver |" in page
    assert "planner.max_depth" not in report.recommendation  # the recommendation names what was varied


def test_cells_share_their_seeds(tmp_path: Path):
    """A key the missions do not read: every cell flies the same missions."""
    table = sweep("paper-five-obstacles", ["scenario.notes=a,b"], out_dir=tmp_path, **TINY)
    results = kept_results(tmp_path)
    for name, data in results.items():
        if "cell-000" in name:
            twin = results[name.replace("cell-000", "cell-001")]
            if name.endswith(".mission.json"):
                data, twin = ({k: v for k, v in d.items() if k != "scenario_toml"} for d in (data, twin))
            assert data == twin
    assert table.groupby("target")["return_mean"].nunique().eq(1).all()


COMMON_SWEEP = ["sweep", "paper-five-obstacles", "--set", "rewards.discount=0.95,0.99", "--solvers", "pomcp,abt", "--targets", "5,1,0.15;1,3,0.15", "--runs", "1", "--simulations", "150", "--no-report"]


def _three_runners(tmp_path: Path, ray: bool) -> dict:
    runners = {"jobs1": ["--jobs", "1"], "jobs2": ["--jobs", "2"]} | ({"ray": ["--ray", "local", "--jobs", "2"]} if ray else {})
    results = {}
    for name, options in runners.items():
        done = ubnav_cli(*COMMON_SWEEP, *options, "--out", str(tmp_path / name))
        assert done.returncode == 0, done.stderr
        results[name] = kept_results(tmp_path / name)
    return results


def test_jobs_1_and_2_fly_identical_missions(tmp_path: Path):
    results = _three_runners(tmp_path, ray=False)
    assert len([k for k in results["jobs1"] if k.endswith(".mission.json")]) == 2 * 2 * 2  # every mission's full record
    assert results["jobs1"] == results["jobs2"]


@needs_ray
def test_ray_local_flies_the_same_missions_as_the_local_pool(tmp_path: Path):
    results = _three_runners(tmp_path, ray=True)
    assert results["jobs1"] == results["jobs2"] == results["ray"]


CLUSTER_SCRIPT = """
set -e
ip link set lo up
trap '@RAY@ stop --force > /dev/null 2>&1' EXIT
@RAY@ start --head --node-ip-address=127.0.0.1 --port=6390 --num-cpus=2 --include-dashboard=false --disable-usage-stats > "$OUT/ray-start.log" 2>&1
@SWEEP@ --ray 127.0.0.1:6390 --out "$OUT/cluster"
RAY_AUTH_TOKEN_PATH="$OUT/wrong-token" @SWEEP@ --ray 127.0.0.1:6390 --out "$OUT/refused" 2> "$OUT/refused.err" && exit 3
exit 0
"""


def _netns_permitted() -> bool:
    return shutil.which("unshare") is not None and subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode == 0


@needs_ray
@pytest.mark.skipif(not _netns_permitted(), reason="`unshare -n` is not permitted here (the Ray cluster test runs in its own network namespace; run as root)")
def test_a_running_ray_cluster_flies_the_same_missions_as_the_local_pool(tmp_path: Path):
    # A cluster started apart from ubnav (`ray start --head`), in a network namespace of its own
    # where only the loopback exists, with Ray's token authentication.
    bin_dir = Path(sys.executable).parent
    for name in ("token", "wrong-token"):
        (tmp_path / name).write_text(secrets.token_hex(32))
    common = " ".join(f"'{a}'" for a in COMMON_SWEEP)
    script = CLUSTER_SCRIPT.replace("@RAY@", str(bin_dir / "ray")).replace("@SWEEP@", f"{bin_dir / 'ubnav'} {common}")
    env = os.environ | {"OUT": str(tmp_path), "RAY_AUTH_TOKEN_PATH": str(tmp_path / "token"), "RAY_USAGE_STATS_ENABLED": "0"}
    done = subprocess.run(["unshare", "-n", "bash", "-c", script], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr + (tmp_path / "ray-start.log").read_text()
    local = ubnav_cli(*COMMON_SWEEP, "--jobs", "1", "--out", str(tmp_path / "local"))
    assert local.returncode == 0, local.stderr
    assert kept_results(tmp_path / "cluster") == kept_results(tmp_path / "local")
    refused = (tmp_path / "refused.err").read_text().strip()
    assert "--ray 127.0.0.1:6390: cannot join the Ray cluster:" in refused and "Traceback" not in refused, refused


KILL_SCRIPT = """
import json, multiprocessing, os, signal, sys, time
from pathlib import Path
from ubnav.campaigns import sweep

runs, killed, addresses = [], [], []

def ray_workers():
    # A Ray worker flying a mission shows the task's name as its command line.
    for pid in os.listdir("/proc"):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
        except (OSError, ValueError):
            continue
        if cmdline.startswith(b"ray::fly_job"):
            yield int(pid)

def pool_workers():
    return [p.pid for p in multiprocessing.active_children()]

def on_run(summary):
    runs.append(summary)
    if len(runs) == 2 and RAY:
        import ray
        addresses.extend(n["NodeManagerAddress"] for n in ray.nodes())
    if len(runs) == 2:
        for pid in WORKERS():
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
            break
        time.sleep(PAUSE)

table = sweep("paper-five-obstacles", ["rewards.move=-2,-5"], out_dir=sys.argv[1], targets=[(5.0, 1.0, 0.15), (1.0, 3.0, 0.15)], runs=3, simulations=400, jobs=2, ray=RAY, on_run=on_run)
print(json.dumps({"killed": killed, "runs": len(runs), "rows": table["runs"].tolist(), "addresses": addresses}))
"""


def _kill_a_worker_mid_sweep(tmp_path: Path, ray: str | None, workers: str, pause: float = 0.0) -> None:
    """``pause``: seconds the driver waits after the kill, so that the pool knows it is broken
    before it hands out the next mission."""
    script = textwrap.dedent(KILL_SCRIPT).replace("RAY", repr(ray)).replace("WORKERS", workers).replace("PAUSE", repr(pause))
    done = subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(report["killed"]) == 1
    total = 2 * 2 * 3
    assert report["runs"] == total  # every mission handed on once
    assert report["rows"] == [3, 3, 3, 3]
    runs = [p for p in tmp_path.glob("cells/*/runs/*.json") if ".mission." not in p.name]
    assert len(runs) == total
    if ray == "local":
        assert report["addresses"] == ["127.0.0.1"]  # the one node, on the loopback address


def test_a_local_worker_killed_mid_sweep_loses_no_mission(tmp_path: Path):
    _kill_a_worker_mid_sweep(tmp_path, None, "pool_workers")


def test_a_pool_broken_while_missions_are_handed_out_loses_no_mission(tmp_path: Path):
    _kill_a_worker_mid_sweep(tmp_path, None, "pool_workers", pause=1.0)


@needs_ray
def test_a_ray_worker_killed_mid_sweep_loses_no_mission(tmp_path: Path):
    _kill_a_worker_mid_sweep(tmp_path, "local", "ray_workers")


def test_ray_missing_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails, as where it is not installed
    with pytest.raises(CampaignError, match=r'--ray needs the optional extra \(pip install "ubnav\[ray\]"'):
        make_runner(2, "local")
    assert str(make_runner(2)) == "2 local workers"


def _in_a_terminal(*args: str) -> tuple[int, str]:
    """Runs ``ubnav ARGS`` with its stderr on a pseudo-terminal (where the progress bars show);
    returns the exit code and what the terminal showed."""
    import pty

    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "ubnav", *args], stdout=subprocess.DEVNULL, stderr=slave, env=os.environ | {"COLUMNS": "200"})
    os.close(slave)
    shown = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # the other end closed
            break
        if not chunk:
            break
        shown += chunk
    os.close(master)
    return proc.wait(timeout=600), shown.decode(errors="replace")


def test_sweep_and_eval_show_missions_success_and_time_left(tmp_path: Path):
    common = ["--targets", "5,1,0.15", "--runs", "2", "--simulations", "150", "--no-report"]
    code, shown = _in_a_terminal("sweep", "paper-five-obstacles", "--set", "rewards.move=-2,-5", *common, "--out", str(tmp_path / "sw"))
    assert code == 0, shown
    assert "4/4" in shown and "missions, success so far" in shown and "left" in shown
    code, shown = _in_a_terminal("eval", "paper-five-obstacles", *common, "--out", str(tmp_path / "ev"))
    assert code == 0, shown
    assert "2/2" in shown and "missions, success so far" in shown


def test_the_docs_python_example_runs(tmp_path: Path, monkeypatch):
    import re

    doc = (Path(__file__).resolve().parent.parent / "docs" / "campaigns.md").read_text()
    (snippet,) = re.findall(r"```python\n(.*?)```", doc, flags=re.S)
    monkeypatch.chdir(tmp_path)
    session: dict = {}
    exec(compile(snippet, "docs/campaigns.md", "exec"), session)
    assert list(session["table"]["rewards.discount"]) == [0.95, 0.97]


def test_an_undiscounted_scenario_flies_with_a_capped_search_depth(tmp_path: Path):
    from ubnav import Scenario, ScenarioError
    from ubnav.missions import evaluate

    text = '[scenario]\nname = "undiscounted"\n[rewards]\ndiscount = 1.0\n[target]\nlocations = [[5.0, 1.0, 0.15]]\n[region]\nmin = [0.0, 0.0, 0.0]\nmax = [6.0, 6.0, 2.2]\n[uav]\nstart = [3.0, 0.55, 0.7]\n'
    with pytest.raises(ScenarioError, match=r"planner\.max_depth: must be set when rewards\.discount is 1"):
        Scenario.from_toml(text)
    capped = Scenario.from_toml(text + "[planner]\nmax_depth = 30\n")
    evaluate(capped, solvers=["pomcp", "abt"], targets=[(5.0, 1.0, 0.15)], runs=1, out_dir=tmp_path, simulations=300)
    missions = [json.loads(p.read_text()) for p in sorted(tmp_path.glob("runs/*.mission.json"))]
    assert [m["solver"] for m in missions] == ["abt", "pomcp"]
    for mission in missions:
        # The simulations go exactly as deep as the cap allows, never deeper.
        assert max(step["planner"]["max_depth"] for step in mission["records"]) == 30, mission["solver"]


def test_the_recommended_setting_follows_the_stated_criterion():
    from ubnav.report.sweep import pooled_table, recommend

    def row(cell, move, target, success, flight):
        return {"cell": cell, "rewards.move": move, "solver": "pomcp", "target": target, "runs": 40, "success_rate": success, "collision_rate": 1 - success, "out_of_region_rate": 0.0, "timeout_rate": 0.0, "flight_time_mean": flight, "flight_time_sd": 1.0, "return_mean": 100.0, "return_stderr": 1.0}

    table = pd.DataFrame([
        row("cell-000", -2, "5 1 0.15", 1.0, 12.0), row("cell-000", -2, "1 3 0.15", 1.0, 14.0),  # all detected, slower
        row("cell-001", -5, "5 1 0.15", 1.0, 10.0), row("cell-001", -5, "1 3 0.15", 1.0, 11.0),  # all detected, faster: best
        row("cell-002", -20, "5 1 0.15", 0.5, 5.0), row("cell-002", -20, "1 3 0.15", 0.5, 5.0),  # fast, but half collide
    ])
    pooled = pooled_table(table, ["rewards.move"])
    assert list(pooled["runs"]) == [80, 80, 80]
    assert pooled["flight_time_mean"].tolist() == [13.0, 10.5, 5.0]
    (rec,) = recommend(pooled, ["rewards.move"])
    assert rec.best["rewards.move"] == -5
    assert [r["rewards.move"] for r in rec.indistinguishable] == [-2]


def test_an_error_handing_on_a_result_leaves_the_missions_in_flight(monkeypatch):
    # A result that cannot be kept (say, a full disk) ends the campaign at once: the pool is
    # not waited for while a mission still flies, only when none does.
    import ubnav
    from ubnav import engine

    waits = []

    class RecordingPool(engine.ProcessPoolExecutor):
        def shutdown(self, wait=True, **options):
            waits.append(wait)
            workers = list((self._processes or {}).values())
            super().shutdown(wait=wait, **options)
            if not wait:  # the slow mission would fly on, a core taken from the tests after
                for worker in workers:
                    worker.terminate()

    monkeypatch.setattr(engine, "ProcessPoolExecutor", RecordingPool)
    scenario = ubnav.load_scenario("paper-five-obstacles").to_toml()
    quick = engine.MissionJob("quick", scenario, (5.0, 1.0, 0.15), "pomcp", 0, None, 50)
    # About a thousand times the quick one's search per step, towards the far corner.
    slow = engine.MissionJob("slow", scenario, (1.0, 6.5, 0.15), "pomcp", 0, None, 50_000)

    def cannot_keep(job, result):
        raise OSError(f"{job.key}: no space left on device")

    with pytest.raises(OSError, match="quick: no space left"):
        engine.ProcessPool(2).run([quick, slow], cannot_keep)
    engine.ProcessPool(1).run([quick], lambda job, result: None)
    assert waits == [False, True]
