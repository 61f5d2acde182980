"""Type stubs of the Rust core's binding (``ubnav._core``). Angles are radians, lengths metres."""

from collections.abc import Callable, Hashable, Sequence
from os import PathLike
from typing import Any, Literal, Protocol, TypeVar

__version__: str
MAX_THREADS: int
MAX_IDENTIFY_REPEATS: int

SolverName = Literal["pomcp", "abt"]
"""A registered solver's name (the core's list, ``SOLVERS``; a test keeps the two equal)."""
SOLVERS: tuple[SolverName, ...]

def solver_catalog() -> list[dict[str, str]]:
    """Each registered solver's ``name``, one-line ``summary`` and default ``leaf`` value
    (``"rollout"`` or ``"heuristic"``)."""

Triple = tuple[float, float, float]
Point = Sequence[float]
"""Three numbers (x, y, z): a tuple, a list or a numpy array."""

UAV_STATE_FIELDS: tuple[str, ...]
"""The columns of a UAV state as a row of numbers (Planner.belief, Episode.states)."""

class Error(Exception):
    """The base of every ubnav exception (ubnav.Error)."""

class ScenarioError(Error, ValueError):
    """A scenario file or text is invalid; the message is ``source: field: problem``."""

class ModelError(Error, RuntimeError):
    """A model could not answer: invalid action, a failing Python callback, or an empty belief."""

class VehicleError(Error, RuntimeError):
    """A vehicle could not be flown: a bad connection string, no heartbeat, a denied command, a
    failed take-off."""

class Rng:
    """A seeded random-number generator (Xoshiro256++); the same seed gives the same stream.

    Integer arguments here and throughout ``_core`` (seeds, counts, ids, actions, cells) outside
    their type's range raise ``ValueError`` naming the argument; ``normal`` needs a finite mean
    and a finite ``sd >= 0``."""
    def __init__(self, seed: int) -> None: ...
    @staticmethod
    def world(seed: int) -> Rng:
        """The world's generator in ``run_episode(model, seed=seed)``: stepping the model with it
        while ``Planner(model, seed=seed)`` plans repeats that episode."""
    def uniform(self) -> float: ...
    def normal(self, mean: float = 0.0, sd: float = 1.0) -> float: ...
    def integer(self, n: int) -> int: ...
    def seed(self) -> int: ...

class Scenario:
    """A validated scenario: a TOML file laid over the paper's defaults."""
    @staticmethod
    def load(path: str | PathLike[str]) -> Scenario: ...
    @staticmethod
    def from_toml(text: str, source: str = "<string>") -> Scenario: ...
    @staticmethod
    def builtin(name: str) -> Scenario: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def target_locations(self) -> list[Triple]: ...
    def to_toml(self) -> str: ...
    def to_json(self) -> str: ...

def builtin_scenarios() -> list[tuple[str, str]]:
    """The built-in scenarios as (name, TOML text) pairs."""

def defaults_toml() -> str:
    """The defaults every scenario is laid over (the paper's numbers), as TOML."""

class UavState:
    @property
    def position(self) -> Triple: ...
    @position.setter
    def position(self, value: Point) -> None: ...
    heading: float
    forward_velocity: float
    lateral_velocity: float
    @property
    def target(self) -> Triple: ...
    @target.setter
    def target(self, value: Point) -> None: ...
    odometry_error: tuple[float, float]
    velocity_bias: tuple[float, float]
    heading_bias: float
    since_fix: float
    fixed_at: tuple[float, float]
    def __init__(
        self,
        position: Point,
        heading: float,
        target: Point,
        forward_velocity: float = 0.0,
        lateral_velocity: float = 0.0,
        odometry_error: tuple[float, float] = (0.0, 0.0),
        velocity_bias: tuple[float, float] = (0.0, 0.0),
        heading_bias: float = 0.0,
        since_fix: float = 0.0,
        fixed_at: tuple[float, float] = (0.0, 0.0),
    ) -> None: ...

class UavObservation:
    """Observed position cell, AR tag read (or None), target (column, row) in the image (or None)."""
    @property
    def cell(self) -> tuple[int, int, int]: ...
    @property
    def tag(self) -> int | None: ...
    @property
    def target(self) -> tuple[int, int] | None: ...
    def __init__(self, cell: tuple[int, int, int], tag: int | None = None, target: tuple[int, int] | None = None) -> None: ...
    def __hash__(self) -> int: ...

class UavModel:
    """The paper's navigation and target-finding POMDP for one scenario and target belief."""
    def __init__(self, scenario: Scenario, target: int | Point | None = None) -> None: ...
    @property
    def num_actions(self) -> int: ...
    @property
    def action_names(self) -> list[str]: ...
    @property
    def discount(self) -> float: ...
    @property
    def reward_range(self) -> tuple[float, float]: ...
    @property
    def target_mean(self) -> Triple: ...
    def summary(self) -> dict[str, Any]: ...
    def sample_initial_state(self, rng: Rng) -> UavState: ...
    def step(self, state: UavState, action: int, rng: Rng) -> tuple[UavState, UavObservation, float, bool]: ...
    def fly(self, state: UavState, action: int, deviation: float = 0.0) -> tuple[UavState, Literal["none", "collision", "out_of_region"]]: ...
    def observation_probability(self, next_state: UavState, action: int, observation: UavObservation) -> float | None: ...
    def footprint(self, state: UavState) -> dict[str, Any]: ...
    def target_image_cell(self, state: UavState) -> tuple[int, int] | None: ...
    def visible_tag(self, state: UavState) -> int | None: ...
    def collides(self, position: Point) -> bool: ...
    def tag_center(self, id: int) -> Triple | None: ...
    def image_cell_angles(self, cell: tuple[int, int]) -> tuple[float, float]: ...
    def image_cell_of_angles(self, angles: tuple[float, float]) -> tuple[int, int] | None: ...

S = TypeVar("S")
O = TypeVar("O", bound=Hashable)

class PythonModel(Protocol[S, O]):
    """What a model written in Python provides; the optional methods may be left out."""
    num_actions: int
    discount: float
    reward_range: tuple[float, float]
    def initial_state(self, rng: Rng) -> S: ...
    def step(self, state: S, action: int, rng: Rng) -> tuple[S, O, float, bool]: ...
    # Optional: legal_actions(state) -> list[int]; tree_actions(state) -> list[int] (what a
    # search tree tries, default the legal ones); preferred_actions(state) -> list[int];
    # observation_probability(next_state, action, observation) -> float;
    # heuristic_value(state) -> float; action_name(action) -> str.

class ParticleBelief:
    """An unweighted particle belief tied to its model (a core model or a PythonModel)."""
    @staticmethod
    def initial(model: UavModel | PythonModel[Any, Any], n: int, rng: Rng) -> ParticleBelief: ...
    def update(
        self,
        action: int,
        observation: Any,
        rng: Rng,
        n: int | None = None,
        method: Literal["rejection", "importance"] = "rejection",
        max_attempts: int | None = None,
    ) -> tuple[ParticleBelief, dict[str, int]]: ...
    def particles(self) -> Sequence[Any]: ...
    def array(self) -> Any:
        """The particles as a numpy array: (n, 9) floats for the UAV model (UAV_STATE_FIELDS)."""
    def __len__(self) -> int: ...

class BenchmarkState:
    """A state of a benchmark problem (opaque: compares, prints)."""

class BenchmarkObservation:
    """An observation of a benchmark problem (opaque: compares, hashes, prints)."""
    def __hash__(self) -> int: ...

class BenchmarkModel:
    """A benchmark problem by its command-line name: ``tiger``, ``rocksample-N-K`` or ``tag``."""
    def __init__(self, name: str) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def num_actions(self) -> int: ...
    @property
    def action_names(self) -> list[str]: ...
    @property
    def discount(self) -> float: ...
    @property
    def reward_range(self) -> tuple[float, float]: ...
    def sample_initial_state(self, rng: Rng) -> BenchmarkState: ...
    def step(self, state: BenchmarkState, action: int, rng: Rng) -> tuple[BenchmarkState, BenchmarkObservation, float, bool]: ...

ModelLike = UavModel | BenchmarkModel | str | PythonModel[Any, Any]
"""A core model, a benchmark problem name (``tiger``, ``rocksample-N-K``, ``tag``,
``uav:SCENARIO[#T]``), or a Python-defined model."""

class Planner:
    """A solver planning step by step on a model (``ubnav.Planner`` wraps it). ``seed`` is the
    episode's seed (the solver draws from its stream 1, as in ``run_episode``); what is None
    is the model's default: a UAV model's scenario ``[planner]`` settings, else the solver's
    (a budget is then needed)."""
    def __init__(
        self,
        model: ModelLike,
        *,
        solver: SolverName = "pomcp",
        seed: int = 0,
        planning_time: float | None = None,
        simulations: int | None = None,
        threads: int = 1,
        knowledge: Literal["legal", "smart"] | None = None,
        leaf: Literal["rollout", "heuristic"] | None = None,
        exploration: float | None = None,
        particles: int | None = None,
    ) -> None: ...
    def plan(self) -> int: ...
    def update(self, action: int, observation: Any) -> dict[str, Any]: ...
    def reset(self, rng: Rng, particles: int | None = None) -> None: ...
    def set_budget(self, *, planning_time: float | None = None, simulations: int | None = None) -> None: ...
    def belief_particles(self) -> tuple[list[Any], list[list[float]] | None]: ...
    @property
    def stats(self) -> dict[str, Any] | None: ...
    @property
    def solver(self) -> str: ...
    @property
    def num_actions(self) -> int: ...
    def action_name(self, action: int) -> str: ...

def run_episode(
    model: ModelLike,
    *,
    solver: SolverName = "pomcp",
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
    threads: int = 1,
    max_steps: int = 200,
    knowledge: Literal["legal", "smart"] | None = None,
    leaf: Literal["rollout", "heuristic"] | None = None,
    exploration: float | None = None,
    particles: int | None = None,
    history: bool = False,
) -> dict[str, Any]:
    """One closed-loop episode: discounted_return, undiscounted_return, steps, terminal,
    simulations, model_steps, belief_resets, wall-clock figures under "timing", and with
    ``history`` the states, actions, observations and rewards under "history". A UAV model
    plans with its scenario's ``[planner]`` settings unless told otherwise."""

def measure_search(model: ModelLike, *, solver: SolverName = "pomcp", seconds: float = 1.0, threads: int = 1, knowledge: Literal["legal", "smart"] = "legal", seed: int = 0) -> dict[str, float | None]:
    """simulations_per_second (ABT: episodes), model_steps_per_second, simulations and seconds of
    one search, and bytes_per_entry (ABT: its stored policy per history entry; POMCP: None)."""

def measure_model_steps(model: ModelLike, *, steps: int = 1_000_000, seed: int = 0) -> dict[str, float | None]:
    """Generative-model steps per second with uniformly random legal actions (bytes_per_entry None)."""

def measure_preferred_actions(model: ModelLike, *, calls: int = 200_000, seed: int = 0) -> float:
    """Preferred-action look-ups per second over states of random legal walks."""

def scenario_routes(scenario: Scenario) -> list[dict[str, Any]]:
    """The geodesic route of the planner's sphere from uav.start to each target location
    (target, length, straight, points, cells, build_seconds); raises ScenarioError naming the
    first location no route reaches."""

def geodesic_route(scenario: Scenario, target: Sequence[float], start: Sequence[float] | None = None) -> dict[str, Any] | None:
    """The geodesic route of the planner's sphere from ``start`` (default uav.start) to
    ``target``, as ``scenario_routes`` gives it; None when no route leads there."""

def check_connection(connection: str) -> None:
    """Raises VehicleError naming the problem if ``connection`` is not a vehicle connection string."""

def seconds_problem(seconds: float) -> str | None:
    """What is wrong with ``seconds`` as a time option (positive, at most a day), or None."""

def simulate_mission(
    scenario: Scenario,
    target: Point,
    *,
    solver: SolverName = "pomcp",
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
    threads: int = 1,
    realtime: bool = False,
    observer: Callable[[str, str], object] | None = None,
    camera: Any | None = None,
) -> str:
    """One simulated mission (built-in vehicle, four PID loops, observation module, the
    solver planning one action ahead); returns the mission record as JSON text. ``camera``
    (``rate`` in frames/s and ``frame(time, truth, readings) -> (tag_fix, target_cell)``) reads
    the tags and the target instead of the synthetic detections.
    ``observer(kind, payload_json)`` is called while it flies: ``started``, ``sample`` (10 Hz),
    ``step_started``, ``step_ended``, ``event``, ``world_changed``, ``finished`` (docs/logs.md). An exception in
    it detaches it and is recorded as an ``observer_error`` event; a KeyboardInterrupt is
    raised once the mission is over."""

def mission_record_schema() -> str:
    """The JSON Schema (draft 2020-12) of the mission records ``simulate_mission`` and
    ``fly_vehicle`` return, as JSON text, generated from the core's record types."""

def identify_simulated(scenario: Scenario) -> dict[str, Any]:
    """The [step_response] tables (dt, velocity, heading, altitude) measured on the built-in
    simulator with the scenario's [vehicle] and [control] values."""

def response_from_log(time: Sequence[float], reference: Sequence[float], measured: Sequence[float], dt: float, duration: float) -> list[float]:
    """The normalised response after the log's first reference change, every dt for duration s."""

def identify_vehicle(scenario: Scenario, connection: str, *, repeats: int = 1, abort: MissionAbort | None = None) -> dict[str, Any]:
    """``repeats`` rounds (1 to ``MAX_IDENTIFY_REPEATS``) of the step-response manoeuvres flown
    on the MAVLink vehicle at ``connection``, each table the mean of its loop's steps: a dict with
    ``step_response`` (dt, velocity, heading, altitude; None with the reason in ``problem`` when a
    loop does not settle within an action), ``noise`` (velocity_sd, heading_sd_deg, altitude_sd,
    samples), ``heading_identified``, ``unrested`` (the steps begun before the vehicle was at rest)
    and ``logs`` (each step's [time, reference, measured] rows; the later rounds' as ``forward-2``).
    Ctrl-C or ``abort.abort()`` lands the vehicle (KeyboardInterrupt); a failure raises
    VehicleError; either carries the steps flown before it as ``logs``."""


class SimVehicle:
    """The built-in multirotor simulator, stepped by hand: rate and climb commands in (the
    simulator's signs: positive pitch rate accelerates forward, positive roll rate to the left),
    sensor readings and the true pose out."""
    def __init__(self, scenario: Scenario, start: Point, heading: float, target: Point, seed: int) -> None: ...
    def send(self, pitch_rate: float, roll_rate: float, yaw_rate: float, climb_rate: float) -> None: ...
    def tick(self, dt: float) -> dict[str, Any]: ...
    def truth(self) -> tuple[float, float, float, float, float, float]: ...
    def event(self) -> Literal["collision", "out_of_region"] | None: ...

class MissionAbort:
    """An operator's abort switch: ``abort()`` lands the vehicle and ends the mission."""
    def __init__(self) -> None: ...
    def abort(self) -> None: ...
    @property
    def aborted(self) -> bool: ...

def fly_vehicle(
    scenario: Scenario,
    connection: str,
    target: Point,
    *,
    solver: SolverName = "pomcp",
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
    threads: int = 1,
    abort: MissionAbort | None = None,
    observer: Callable[[str, str], object] | None = None,
    camera: Any | None = None,
) -> str:
    """One mission flown on the MAVLink vehicle at ``connection`` in real time; returns the
    mission record as JSON text. ``observer`` sees it while it flies, as in
    ``simulate_mission``; ``camera`` as there, in place of LANDING_TARGET messages. Ctrl-C or
    ``abort.abort()`` lands the vehicle."""
