"""Missions per second of `ubnav sweep` with 1 and with 2 workers (docs/campaigns.md).

    python benches/campaign_throughput.py [--ray local] [--rounds 2] [--runs 12] [--simulations 5000]

Each round flies the same lock-step sweep once with --jobs 1 and once with --jobs 2 (alternating,
so that a change in the machine's load falls on both), each into a fresh directory. The rate is
counted between the first and the last mission kept (the modification times of the run files),
so that starting the workers (a Ray instance takes seconds) is not counted. Prints one line per
sweep and the ratio of the mean rates.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path


def rate(out: Path) -> tuple[int, float]:
    """Missions kept and missions per second between the first and the last."""
    times = sorted(p.stat().st_mtime for p in out.glob("cells/*/runs/*.json") if ".mission." not in p.name)
    return len(times), (len(times) - 1) / (times[-1] - times[0])


def sweep(out: Path, jobs: int, args: argparse.Namespace) -> None:
    runner = ["--ray", args.ray] if args.ray else []
    command = [sys.executable, "-m", "ubnav", "sweep", "paper-five-obstacles", "--set", "rewards.move=-2,-5", "--runs", str(args.runs), "--simulations", str(args.simulations), "--jobs", str(jobs), *runner, "--no-report", "--out", str(out)]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ray", help="as ubnav sweep --ray (e.g. local); default: the local process pool")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--runs", type=int, default=12, help="runs per target (4 targets, 2 cells)")
    parser.add_argument("--simulations", type=int, default=5000)
    args = parser.parse_args()
    rates: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory(prefix="ubnav-throughput-") as tmp:
        for r in range(args.rounds):
            for jobs in (1, 2):
                out = Path(tmp) / f"round{r}-jobs{jobs}"
                sweep(out, jobs, args)
                n, missions_per_second = rate(out)
                rates[jobs].append(missions_per_second)
                print(f"round {r}, {jobs} worker(s): {n} missions, {missions_per_second:.2f} missions/s", flush=True)
    one, two = (sum(v) / len(v) for v in (rates[1], rates[2]))
    print(f"mean: 1 worker {one:.2f} missions/s, 2 workers {two:.2f} missions/s, ratio {two / one:.2f}")


if __name__ == "__main__":
    main()
