"""Tag-seeking under drifting odometry (issue 15, the paper's Figure 9d): in
scenarios/tag-seeking-narrow-gap.toml the only way to the target is a 1.2 m gap whose tag, beside
it, is out of view on the straight way. The planner detours to read the tag first when the
velocity bias leaves more error at the gap than it allows, and flies straight when it does not.
docs/missions.md ("Tag-seeking") has the table these missions are a corner of."""

from pathlib import Path

import pytest

import ubnav
from ubnav.missions import run_mission

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "tag-seeking-narrow-gap.toml"
SIMS = 5000


def with_velocity_bias(tmp_path: Path, sd: float):
    path = tmp_path / f"tag-seeking-{sd}.toml"
    path.write_text(SCENARIO.read_text() + f"\n[sensors]\nvelocity_bias_sd = {sd}\n")
    return ubnav.load_scenario(path)


def first_fix_before_the_wall(record: dict) -> bool:
    """The first action during which the observation module applied a tag fix ended in front of
    the wall (y < 4.0): the tag was read on the way to the gap, not past it."""
    steps = [r for r in record["records"] if r["tag_fixes"] > 0]
    return bool(steps) and steps[0]["true_pose"][1] < 4.0


@pytest.mark.parametrize("solver", ["pomcp", "abt"])
def test_the_planner_reads_the_tag_first_only_when_the_drift_needs_it(tmp_path, solver):
    drifting, shipped = with_velocity_bias(tmp_path, 0.03), with_velocity_bias(tmp_path, 0.003)
    target = drifting.target_locations[0]
    seeds = range(4)
    # 0.03 m/s: 0.3 m of error per axis expected at the gap without a fix, which its 0.3 m each
    # side of the collision radius does not allow. The approach to the wall is itself a risk
    # the planner takes (docs/missions.md: about 60% of these missions detect the target), so
    # the test asks for the seeking, not the success: at least half the missions read the tag
    # in front of the wall (a vehicle that drew a small bias may pass without it).
    drifted = [run_mission(drifting, target, solver=solver, seed=seed, simulations=SIMS) for seed in seeds]
    seeking = [first_fix_before_the_wall(r) for r in drifted]
    assert 2 * sum(seeking) >= len(seeking), [(r["outcome"], r["tag_fixes"]) for r in drifted]
    # The shipped 0.003 m/s: 0.05 m expected, no detour for the tag, and every mission through.
    for seed in seeds:
        record = run_mission(shipped, target, solver=solver, seed=seed, simulations=SIMS)
        assert record["outcome"] == "detected" and record["tag_fixes"] == 0, (seed, record["outcome"], record["tag_fixes"])
