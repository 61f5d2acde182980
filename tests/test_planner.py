"""The Python planning API: step-by-step planning over any model, numpy in and out."""

import numpy as np
import pytest

import ubnav


def step_by_step(model, seed, max_steps, **settings):
    """The loop a user writes: plan, act in the world, tell the planner; as run_episode does."""
    planner = ubnav.Planner(model, seed=seed, **settings)
    world = ubnav.Rng.world(seed)
    state = model.sample_initial_state(world)
    actions, rewards, discounted, weight = [], [], 0.0, 1.0
    for _ in range(max_steps):
        action = planner.plan()
        state, observation, reward, terminal = model.step(state, action, world)
        actions.append(action)
        rewards.append(reward)
        discounted += weight * reward
        weight *= model.discount
        if terminal:
            break
        planner.update(action, observation)
    return actions, rewards, discounted


@pytest.mark.parametrize("solver", ["pomcp", "abt"])
def test_a_tiger_episode_step_by_step_is_run_episode(solver):
    model = ubnav.BenchmarkModel("tiger")
    for seed in range(3):
        actions, rewards, discounted = step_by_step(model, seed, 30, solver=solver, simulations=300)
        episode = ubnav.run_episode(model, solver, seed=seed, max_steps=30, simulations=300)
        assert actions == episode.actions.tolist()
        assert rewards == episode.rewards.tolist()
        assert discounted == pytest.approx(episode.discounted_return)
        # Tiger always opens a door within 30 steps at this budget: the loop really ran.
        assert 2 in actions or 1 in actions


def test_a_uav_episode_step_by_step_is_run_episode():
    model = ubnav.UavModel(ubnav.load_scenario("paper-five-obstacles"), 3)
    actions, rewards, discounted = step_by_step(model, 4, 60, simulations=300)
    episode = ubnav.run_episode(model, seed=4, max_steps=60, simulations=300)
    assert actions == episode.actions.tolist()
    assert discounted == pytest.approx(episode.discounted_return)
    assert episode.terminal and episode.rewards[-1] > 0, "the UAV finds the target"


def test_a_python_model_draws_from_the_world_stream_as_when_python_steps_it():
    """The core hands a Python model a generator continuing its stream and takes the stream
    back after the call: a Python loop with Rng.world(seed) is run_episode's episode."""

    class Walk:
        num_actions, discount, reward_range = 2, 0.9, (-1.0, 1.0)

        def initial_state(self, rng):
            return rng.integer(5)

        def step(self, state, action, rng):
            nxt = state + (1 if action else -1) * (1 + rng.integer(2))
            return nxt, nxt % 3, (1.0 if nxt % 3 == 0 else -0.1) + 0.01 * rng.uniform(), abs(nxt) > 6

        # The core's step-by-step loop needs the same entry point name as core models.
        sample_initial_state = initial_state

    model = Walk()
    for seed in (0, 5):
        actions, rewards, discounted = step_by_step(model, seed, 15, simulations=200)
        episode = ubnav.run_episode(model, seed=seed, max_steps=15, simulations=200)
        assert actions == episode.actions.tolist() and rewards == episode.rewards.tolist()
        assert discounted == pytest.approx(episode.discounted_return)


def test_a_uav_model_plans_with_its_scenarios_settings_by_default():
    """The issue's hovering defaults: run_episode(model) hovered for 60 steps (return -55.9).
    With the scenario's planner settings (preferred rollouts) it finds the target; the budget
    here is simulations, the rest is the scenario's."""
    model = ubnav.UavModel(ubnav.load_scenario("paper-five-obstacles"), 3)
    flown = [ubnav.run_episode(model, seed=s, simulations=500, max_steps=60) for s in range(3)]
    assert all(e.terminal and e.rewards[-1] > 0 for e in flown), [e.discounted_return for e in flown]
    hover = model.action_names.index("hover")
    assert all(np.mean(e.actions == hover) < 0.5 for e in flown)
    # Told otherwise (uniform rollouts), it may not: the override reaches the solver.
    legal = [ubnav.run_episode(model, seed=s, simulations=500, max_steps=60, knowledge="legal") for s in range(3)]
    assert sum(e.discounted_return for e in legal) < sum(e.discounted_return for e in flown)


def test_a_benchmark_problem_needs_a_budget():
    with pytest.raises(ValueError, match="planning time or a number of simulations"):
        ubnav.Planner("tiger")


def test_the_belief_and_the_statistics_are_arrays():
    model = ubnav.UavModel(ubnav.load_scenario("paper-five-obstacles"), np.array([5.0, 6.0, 0.15]))
    planner = ubnav.Planner(model, simulations=200, particles=300)
    belief = planner.belief
    assert belief.shape == (300, len(ubnav.UAV_STATE_FIELDS))
    target = belief[:, ubnav.UAV_STATE_FIELDS.index("target_x") :]
    assert np.allclose(target.mean(axis=0), [5.0, 6.0, 0.15], atol=0.2)
    assert planner.stats is None
    action = planner.plan()
    stats = planner.stats
    assert stats["simulations"] == 200
    assert stats["visits"].shape == (model.num_actions,)
    assert np.nanargmax(stats["values"]) == action


def test_update_takes_the_observation_as_step_returns_it_and_refuses_others():
    model = ubnav.UavModel(ubnav.load_scenario("paper-five-obstacles"), 3)
    planner = ubnav.Planner(model, simulations=100)
    world = ubnav.Rng.world(0)
    state = model.sample_initial_state(world)
    action = planner.plan()
    _, observation, _, _ = model.step(state, action, world)
    with pytest.raises(TypeError, match="UavObservation"):
        planner.update(action, (1, 2, 3))
    report = planner.update(action, observation)
    assert report["particles"] == len(planner.belief) > 0


def test_a_python_model_plans_step_by_step_with_a_numeric_belief():
    class Coin:
        """Guess a biased coin's side (state 0 or 1) from noisy peeks (action 2)."""

        num_actions, discount, reward_range = 3, 0.95, (-10.0, 10.0)

        def initial_state(self, rng):
            return int(rng.uniform() < 0.5)

        def step(self, state, action, rng):
            if action == 2:
                seen = state if rng.uniform() < 0.85 else 1 - state
                return state, seen, -1.0, False
            return state, -1, (10.0 if action == state else -10.0), True

    model = Coin()
    planner = ubnav.Planner(model, simulations=300, seed=2)
    assert planner.belief.dtype == float and set(np.unique(planner.belief)) <= {0.0, 1.0}
    assert planner.plan() == 2, "peeks first"
    planner.update(2, 1)
    planner.update(2, 1)
    assert planner.belief.mean() > 0.9
    assert planner.plan() == 1

    class GuessOnly(Coin):
        def tree_actions(self, state):
            return [0, 1]

    # A tree given only the guesses never peeks, though peeking is worth it.
    assert ubnav.Planner(GuessOnly(), simulations=300, seed=2).plan() in (0, 1)


def test_points_are_accepted_as_numpy_arrays():
    scenario = ubnav.load_scenario("paper-five-obstacles")
    model = ubnav.UavModel(scenario, np.array([5.0, 6.0, 0.15]))
    assert model.target_mean == (5.0, 6.0, 0.15)
    state = ubnav.UavState(np.array([1.0, 1.0, 1.0]), 0.0, np.array([5.0, 6.0, 0.15]))
    state.position = np.array([2.0, 1.0, 1.0])
    assert state.position == (2.0, 1.0, 1.0)
    assert not model.collides(np.array([1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="position must be three numbers"):
        model.collides(np.array([1.0, 1.0]))


def test_errors_print_as_ubnav_classes_and_load_scenario_raises_scenario_error(tmp_path):
    from ubnav.logs.mission_log import LogError
    from ubnav.report import ReportError

    assert repr(ubnav.ScenarioError) == "<class 'ubnav.ScenarioError'>"
    assert ubnav.ModelError.__module__ == "ubnav"
    # One family, each also the built-in kind it was.
    assert issubclass(ubnav.ScenarioError, ubnav.Error) and issubclass(ubnav.ScenarioError, ValueError)
    assert issubclass(ubnav.ModelError, ubnav.Error) and issubclass(ubnav.ModelError, RuntimeError)
    assert issubclass(ubnav.VehicleError, ubnav.Error) and issubclass(ubnav.VehicleError, RuntimeError)
    assert issubclass(ReportError, ubnav.Error) and issubclass(LogError, ubnav.Error)
    with pytest.raises(ubnav.Error, match="no state|action"):
        ubnav.Planner("tiger", simulations=10).update(99, None)
    missing = tmp_path / "nope.toml"
    with pytest.raises(ubnav.ScenarioError):
        ubnav.Scenario.load(missing)
    with pytest.raises(ubnav.ScenarioError, match="no such scenario file"):
        ubnav.load_scenario(missing)
