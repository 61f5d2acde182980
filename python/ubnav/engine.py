"""The engine under ``ubnav eval`` and ``ubnav sweep``: missions flown by workers, their results
streamed back to the caller as they finish.

A :class:`MissionJob` says everything a mission needs (the scenario as TOML text, so that any
worker, on this machine or another, can rebuild it); :func:`fly_job` flies one and returns its
record, and its flight log's bytes when the job asks for the log. Two runners fly a list of
jobs and call ``on_result(job, result)`` in the caller's thread as each finishes:

- :class:`ProcessPool`: ``jobs`` worker processes on this machine;
- :class:`RayRunner`: each mission a Ray task on an existing cluster (``address``), or on a Ray
  instance started here and bound to 127.0.0.1 (``"local"``). Ray is an optional extra
  (``pip install "ubnav[ray]"``), imported only here.

A worker that dies has its missions flown again by another; a mission's result is handed on
once, whatever happened to the workers.
"""

from __future__ import annotations

import os
import signal
import tempfile
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import lru_cache
from multiprocessing import get_context
from pathlib import Path

# A job is flown again at most this often after its worker died, on either runner; then the
# campaign stops with an error naming it (a mission that kills every worker it reaches).
MAX_RETRIES = 3


@dataclass(frozen=True)
class MissionJob:
    """One mission of a campaign. ``key`` is unique in the campaign (the caller's name for where
    its result goes); ``log``: return the full record's flight log too."""

    key: str
    scenario_toml: str
    target: tuple[float, float, float]
    solver: str
    seed: int
    planning_time: float | None
    simulations: int | None
    log: bool = False


@dataclass(frozen=True)
class MissionResult:
    record: dict
    mcap: bytes | None = None


@lru_cache(maxsize=16)
def _scenario(toml_text: str):
    from ubnav._core import Scenario

    return Scenario.from_toml(toml_text, "campaign scenario")


def fly_job(job: MissionJob) -> MissionResult:
    """Flies ``job`` in this process: the same result wherever it runs."""
    from ubnav.logs.mission_log import MissionLog
    from ubnav.missions import run_mission

    scenario = _scenario(job.scenario_toml)
    options = {"solver": job.solver, "seed": job.seed, "planning_time": job.planning_time, "simulations": job.simulations}
    if not job.log:
        return MissionResult(run_mission(scenario, job.target, **options))
    with tempfile.TemporaryDirectory(prefix="ubnav-mission-") as tmp:
        path = Path(tmp) / "mission.mcap"
        with MissionLog(scenario, job.target, path) as log:
            record = run_mission(scenario, job.target, observer=log, **options)
        return MissionResult(record, path.read_bytes())


OnResult = Callable[[MissionJob, MissionResult], None]


class CampaignError(RuntimeError):
    """A campaign could not be flown: a mission kept killing its workers, or Ray is missing."""


class ProcessPool:
    """``jobs`` worker processes on this machine (they ignore Ctrl-C: the driver handles it)."""

    def __init__(self, jobs: int = 1):
        if jobs < 1:
            raise ValueError("jobs must be at least 1")
        self.jobs = jobs

    def __str__(self) -> str:
        return f"{self.jobs} local worker{'s' * (self.jobs != 1)}"

    def run(self, jobs: Sequence[MissionJob], on_result: OnResult) -> None:
        pending = list(jobs)[::-1]  # popped from the end: flown in the given order
        retries: dict[str, int] = {}
        while pending:
            broken = self._run_pool(pending, on_result)
            for job in broken:
                retries[job.key] = retries.get(job.key, 0) + 1
                if retries[job.key] > MAX_RETRIES:
                    raise CampaignError(f"mission {job.key}: its worker died {retries[job.key]} times; giving up")
            pending.extend(broken[::-1])

    def _run_pool(self, pending: list[MissionJob], on_result: OnResult) -> list[MissionJob]:
        """Flies ``pending`` (emptied as jobs are handed out) until done or a worker dies;
        returns the jobs that were in flight when it died."""
        # Spawned, not forked: the driver has threads (progress bar, Ray, the caller's).
        pool = ProcessPoolExecutor(max_workers=self.jobs, mp_context=get_context("spawn"), initializer=_ignore_sigint)
        in_flight: dict[Future, MissionJob] = {}
        try:
            while pending or in_flight:
                while pending and len(in_flight) < 2 * self.jobs:
                    job = pending.pop()
                    try:
                        in_flight[pool.submit(fly_job, job)] = job
                    except BrokenProcessPool:
                        # A worker died before this job was handed out: it never flew.
                        pending.append(job)
                        return _salvage(in_flight, on_result)
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for future in done:
                    job = in_flight.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        return [job, *_salvage(in_flight, on_result)]
                    on_result(job, result)
            return []
        except KeyboardInterrupt:
            # Ctrl-C: the missions in flight finish and are handed on (a resume keeps them);
            # the ones not started are dropped.
            for future in in_flight:
                future.cancel()
            wait(in_flight)
            _salvage(in_flight, on_result)
            raise
        finally:
            # Waited for when nothing handed out still flies (a pool left shutting down races the
            # interpreter's exit: CPython's _python_exit wakes a manager thread whose pipe is
            # already closed, an OSError at exit); an error, or a second Ctrl-C, while missions
            # fly leaves them rather than waiting minutes for them.
            pool.shutdown(wait=all(future.done() for future in in_flight), cancel_futures=True)


def _salvage(in_flight: dict[Future, MissionJob], on_result: OnResult) -> list[MissionJob]:
    """After a worker died: hands on the results that came back all the same; returns the
    jobs to fly again."""
    lost = []
    for future, job in in_flight.items():
        if future.done() and not future.cancelled() and future.exception() is None:
            on_result(job, future.result())
        else:
            lost.append(job)
    in_flight.clear()
    return lost


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


RAY_MISSING = 'Ray is not installed: --ray needs the optional extra (pip install "ubnav[ray]", or pip install ".[ray]" in a checkout)'


def _import_ray(local: bool):
    if local:
        # Ray takes the machine's network address as the node's, even when told 127.0.0.1,
        # unless it is told this is no cluster; then every server binds to 127.0.0.1. Usage
        # statistics are not sent either.
        os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        import ray
        from ray._private import ray_constants
    except ImportError:
        raise CampaignError(RAY_MISSING) from None
    if local:
        ray_constants.ENABLE_RAY_CLUSTER = False  # when ray was imported before
    return ray


class RayRunner:
    """Each mission a Ray task. ``address``: a running cluster's (``ray://HOST:PORT``, or
    ``auto``), whose CPUs all take missions; or ``"local"``: a Ray instance started here for the
    campaign, bound to 127.0.0.1, with ``workers`` CPUs. The cluster's nodes need ubnav installed
    (the same version)."""

    def __init__(self, address: str, workers: int | None = None):
        if not address:
            raise ValueError("--ray: give a cluster address or 'local'")
        if workers is not None and workers < 1:
            raise ValueError("jobs must be at least 1")
        self.address = address
        self.workers = workers
        self._ray = _import_ray(address == "local")

    def __str__(self) -> str:
        return f"a local Ray instance with {self.workers} worker{'s' * (self.workers != 1)}" if self.address == "local" else f"the Ray cluster at {self.address}"

    def run(self, jobs: Sequence[MissionJob], on_result: OnResult) -> None:
        ray = self._ray
        started = not ray.is_initialized()
        if started:
            self._init()
        try:
            self._stream(ray, list(jobs), on_result)
        finally:
            if started:
                ray.shutdown()

    def _init(self) -> None:
        ray = self._ray
        quiet = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        if self.address == "local":
            ray.init(num_cpus=self.workers, _node_ip_address="127.0.0.1", **quiet)
        else:
            try:
                ray.init(address=self.address, **quiet)
            except (ConnectionError, ray.exceptions.AuthenticationError) as e:
                reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
                raise CampaignError(f"--ray {self.address}: cannot join the Ray cluster: {reason}") from None

    def _stream(self, ray, jobs: list[MissionJob], on_result: OnResult) -> None:
        # A task whose worker dies is retried by Ray on another; a Python error in the mission is
        # not (it would fail again) and stops the campaign.
        task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(fly_job)
        window = 2 * max(1, int(ray.cluster_resources().get("CPU", 1)))
        pending = jobs[::-1]
        in_flight: dict = {}
        try:
            while pending or in_flight:
                while pending and len(in_flight) < window:
                    job = pending.pop()
                    in_flight[task.remote(job)] = job
                done, _ = ray.wait(list(in_flight), num_returns=1)
                for ref in done:
                    job = in_flight.pop(ref)
                    on_result(job, _ray_result(ray, ref, job))
        finally:
            for ref in in_flight:
                ray.cancel(ref, force=True)


def _ray_result(ray, ref, job: MissionJob) -> MissionResult:
    try:
        return ray.get(ref)
    except ray.exceptions.WorkerCrashedError:
        raise CampaignError(f"mission {job.key}: its Ray worker died {MAX_RETRIES + 1} times; giving up") from None
    except ray.exceptions.RayTaskError as e:
        raise e.as_instanceof_cause() from None


def make_runner(jobs: int = 1, ray: str | None = None) -> ProcessPool | RayRunner:
    """The runner the command line asks for: ``--ray ADDRESS`` (``local``: with ``jobs``
    workers), else a pool of ``jobs`` processes."""
    return RayRunner(ray, workers=jobs) if ray is not None else ProcessPool(jobs)


class Results:
    """Hands each job's result on once: a result for a key already handed on (a mission flown
    again after a worker was lost after all) is dropped."""

    def __init__(self, on_result: OnResult):
        self._on_result = on_result
        self._seen: set[str] = set()

    def __call__(self, job: MissionJob, result: MissionResult) -> None:
        if job.key in self._seen:
            return
        self._seen.add(job.key)
        self._on_result(job, result)


def fly(jobs: Iterable[MissionJob], runner, on_result: OnResult) -> None:
    """Flies ``jobs`` with ``runner``, calling ``on_result`` once per job as each finishes."""
    jobs = list(jobs)
    keys = [j.key for j in jobs]
    if len(set(keys)) != len(keys):
        raise ValueError("a campaign's missions need distinct keys")
    runner.run(jobs, Results(on_result))

