"""Planning step by step and whole episodes, with numpy arrays in and out.

The solvers are the core's (``ubnav._core.Planner``); this module gives them a Python face:
the belief as an array, the search statistics, and episode histories as arrays or a table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ubnav import _core

#: The columns of a UAV state row: position (m), heading (rad), body velocities (m/s), target (m).
UAV_STATE_FIELDS: tuple[str, ...] = tuple(_core.UAV_STATE_FIELDS)


def _states_array(states: Sequence[Any], rows: Sequence[Sequence[float]] | None) -> np.ndarray:
    """Number rows as a float array (one row per state); other states as an array of them."""
    if rows is not None:
        return np.asarray(rows, dtype=float).reshape(len(rows), -1)
    try:
        # Python models with numeric states (numbers, tuples of numbers) get a numeric array.
        return np.asarray(list(states), dtype=float)
    except (TypeError, ValueError):
        out = np.empty(len(states), dtype=object)
        out[:] = list(states)
        return out


class Planner:
    """A POMCP or ABT solver planning on ``model`` one step at a time.

    ``solver`` is one of the core's registered solvers (``ubnav._core.SOLVERS``). ``model`` is
    a :class:`ubnav.UavModel`, a :class:`ubnav.BenchmarkModel` (Tiger, RockSample,
    Tag), a benchmark name (``"tiger"``) or a Python-defined model (see ``docs/python.md``). A
    UAV model plans with its scenario's ``[planner]`` settings (planning time, rollouts, leaf
    values, particles) unless told otherwise; other models need ``simulations=`` or
    ``planning_time=``. ``knowledge`` (``"legal"`` or ``"smart"``), ``leaf`` (``"rollout"``
    or ``"heuristic"``), ``exploration`` and ``particles`` override those defaults.

    ``seed`` is an episode seed: with ``world = ubnav.Rng.world(seed)`` stepping the model, the
    loop below repeats ``ubnav.run_episode(model, seed=seed)`` exactly (same budget).

    >>> import ubnav
    >>> model = ubnav.BenchmarkModel("tiger")
    >>> planner = ubnav.Planner(model, simulations=500, seed=3)
    >>> world = ubnav.Rng.world(3)
    >>> state = model.sample_initial_state(world)
    >>> action = planner.plan()
    >>> state, observation, reward, terminal = model.step(state, action, world)
    >>> report = planner.update(action, observation)
    >>> planner.belief.shape[0] >= 1
    True
    """

    def __init__(
        self,
        model: Any,
        solver: str = "pomcp",
        *,
        seed: int = 0,
        planning_time: float | None = None,
        simulations: int | None = None,
        threads: int = 1,
        knowledge: str | None = None,
        leaf: str | None = None,
        exploration: float | None = None,
        particles: int | None = None,
    ) -> None:
        self.model = model
        self._core = _core.Planner(
            model,
            solver=solver,
            seed=seed,
            planning_time=planning_time,
            simulations=simulations,
            threads=threads,
            knowledge=knowledge,
            leaf=leaf,
            exploration=exploration,
            particles=particles,
        )

    @property
    def solver(self) -> str:
        """``"pomcp"`` or ``"abt"``.

        >>> Planner("tiger", "abt", simulations=10).solver
        'abt'
        """
        return self._core.solver

    def plan(self) -> int:
        """Searches from the current belief within the budget; returns the best action.

        >>> Planner("tiger", simulations=200).plan() in (0, 1, 2)
        True
        """
        return self._core.plan()

    def update(self, action: int, observation: Any) -> dict:
        """Follows the real ``action`` and ``observation`` (exactly as ``model.step`` returns
        it) and returns how the new belief was made: ``particles``, ``reused`` from the search,
        ``transformed``, ``rejection``, ``importance``, ``node_in_tree``. Raises
        :class:`ubnav.ModelError` when no particle explains the observation (the belief stays;
        :meth:`reset` starts again from the initial belief).

        >>> import ubnav
        >>> model = ubnav.BenchmarkModel("tiger")
        >>> planner, world = Planner(model, simulations=200), ubnav.Rng.world(0)
        >>> _, observation, _, _ = model.step(model.sample_initial_state(world), 0, world)
        >>> planner.update(0, observation)["particles"] > 0
        True
        """
        return self._core.update(action, observation)

    def reset(self, rng: _core.Rng, particles: int | None = None) -> None:
        """Forgets the search and restarts from ``particles`` (default: the planner's) samples
        of the initial belief drawn with ``rng``.

        >>> import ubnav
        >>> planner = Planner("tiger", simulations=100)
        >>> planner.reset(ubnav.Rng(1), particles=50)
        >>> len(planner.belief)
        50
        """
        self._core.reset(rng, particles)

    def set_budget(self, *, planning_time: float | None = None, simulations: int | None = None) -> None:
        """Changes the budget of later plans.

        >>> planner = Planner("tiger", simulations=100)
        >>> planner.set_budget(simulations=20)
        >>> planner.plan() in (0, 1, 2)
        True
        """
        self._core.set_budget(planning_time=planning_time, simulations=simulations)

    @property
    def belief(self) -> np.ndarray:
        """The current belief's particles: for a UAV model an ``(n, 9)`` float array with the
        columns :data:`UAV_STATE_FIELDS`; for a Python model with numeric states a float
        array; otherwise an array of the state objects.

        >>> import ubnav
        >>> model = ubnav.UavModel(ubnav.load_scenario("paper-five-obstacles"), 3)
        >>> Planner(model, particles=100).belief.shape
        (100, 9)
        """
        states, rows = self._core.belief_particles()
        return _states_array(states, rows)

    @property
    def stats(self) -> dict | None:
        """The last plan's search statistics (None before the first plan): ``simulations``,
        ``model_steps``, ``belief_nodes``, ``action_nodes``, ``max_tree_depth``,
        ``max_depth``, ``threads``, ``planning_seconds``, and per root action ``visits`` and
        ``values`` as arrays indexed by action.

        >>> planner = Planner("tiger", simulations=300)
        >>> _ = planner.plan()
        >>> planner.stats["simulations"], int(planner.stats["visits"].sum()) >= 300
        (300, True)
        """
        stats = self._core.stats
        if stats is None:
            return None
        visits = np.zeros(self._core.num_actions, dtype=np.int64)
        values = np.full(self._core.num_actions, np.nan)
        for a in stats.pop("root_actions"):
            visits[a["action"]], values[a["action"]] = a["visits"], a["value"]
        return stats | {"visits": visits, "values": values}

    def action_name(self, action: int) -> str:
        """The model's name of ``action``.

        >>> Planner("tiger", simulations=10).action_name(0)
        'listen'
        """
        return self._core.action_name(action)

    def __repr__(self) -> str:
        return f"Planner({self.model!r}, solver={self.solver!r})"


@dataclass
class Episode:
    """What happened in an episode: ``states`` (the initial state, then one after each
    action; a float array with :data:`UAV_STATE_FIELDS` columns for the UAV model),
    ``actions`` and ``rewards`` (arrays, one per step) and ``observations`` (as the model's
    ``step`` returns them). Also the episode's summary numbers.

    >>> episode = run_episode("tiger", simulations=200, seed=1, max_steps=3)
    >>> len(episode), episode.actions.shape, episode.rewards.shape
    (3, (3,), (3,))
    """

    states: np.ndarray
    actions: np.ndarray
    observations: list
    rewards: np.ndarray
    discounted_return: float
    undiscounted_return: float
    steps: int
    terminal: bool
    simulations: int
    model_steps: int
    belief_resets: int
    planning_seconds: float

    def __len__(self) -> int:
        return len(self.actions)

    def table(self) -> list[dict]:
        """One row per step: ``step``, ``state`` (before the action), ``action``,
        ``observation``, ``reward``.

        >>> run_episode("tiger", simulations=200, seed=1, max_steps=2).table()[0]["step"]
        0
        """
        return [
            {"step": i, "state": self.states[i], "action": int(self.actions[i]), "observation": self.observations[i], "reward": float(self.rewards[i])}
            for i in range(len(self))
        ]


def run_episode(model: Any, solver: str = "pomcp", *, seed: int = 0, max_steps: int = 200, **settings) -> Episode:
    """One closed-loop episode on ``model``: plan, act in the world simulated by the model,
    follow the observation, until a terminal state or ``max_steps``. ``settings`` are those of
    :class:`Planner`; a UAV model flies with its scenario's planner settings by default.

    >>> import ubnav
    >>> episode = ubnav.run_episode("tiger", simulations=500, seed=0, max_steps=10)
    >>> float(episode.rewards.sum()) == episode.undiscounted_return
    True
    """
    d = _core.run_episode(model, solver=solver, seed=seed, max_steps=max_steps, history=True, **settings)
    h = d["history"]
    states = h["states"]
    rows = states if states and isinstance(states[0], list) else None
    return Episode(
        states=_states_array(states, rows),
        actions=np.asarray(h["actions"], dtype=np.int64),
        observations=list(h["observations"]),
        rewards=np.asarray(h["rewards"], dtype=float),
        discounted_return=d["discounted_return"],
        undiscounted_return=d["undiscounted_return"],
        steps=d["steps"],
        terminal=d["terminal"],
        simulations=d["simulations"],
        model_steps=d["model_steps"],
        belief_resets=d["belief_resets"],
        planning_seconds=d["timing"]["planning_seconds"],
    )
