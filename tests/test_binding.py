"""The Python binding: round trips, errors as exceptions, determinism, Python-defined models."""

import math

import pytest

import ubnav
from ubnav import ModelError, ParticleBelief, Rng, Scenario, ScenarioError, UavModel, UavObservation, UavState

FORWARD, BACKWARD, ROLL_LEFT, ROLL_RIGHT, UP, DOWN, HOVER = range(7)


@pytest.fixture(scope="module")
def five() -> UavModel:
    return UavModel(ubnav.load_scenario("paper-five-obstacles"), target=3)


@pytest.fixture(scope="module")
def four() -> UavModel:
    return UavModel(Scenario.builtin("paper-four-obstacles-tags"))


def paper_model(name: str, target: int = 0) -> UavModel:
    """The scenario under the paper's independent-error odometry model, which has a likelihood."""
    text = Scenario.builtin(name).to_toml().replace('odometry_model = "drift"', 'odometry_model = "independent"')
    return UavModel(Scenario.from_toml(text), target)


def at(x, y, z, target=(5.0, 6.0, 0.15)) -> UavState:
    return UavState((x, y, z), math.radians(90.0), target)


def test_model_constants(five):
    assert five.num_actions == 7
    assert five.action_names == ["forward", "backward", "roll_left", "roll_right", "up", "down", "hover"]
    assert five.discount == 0.97
    assert five.reward_range == (-70.0, 300.0)
    assert five.target_mean == (5.0, 6.0, 0.15)


def test_noiseless_transition_by_hand(five):
    nxt, event = five.fly(at(3.0, 0.55, 0.7), FORWARD)
    assert event == "none"
    # 0.6 m/s · 0.1 s · Σ interval means of the velocity response (8.132) = 0.48792 m along +y.
    assert nxt.position == pytest.approx((3.0, 0.55 + 0.48792, 0.7), abs=1e-12)
    assert nxt.forward_velocity == pytest.approx(0.6)
    up, _ = five.fly(at(3.0, 0.55, 0.7), UP)
    assert up.position[2] == pytest.approx(0.7 + 0.3 * 1.009)


def test_collision_and_region_events(four):
    _, event = four.fly(at(3.0, 1.15, 0.7), FORWARD)
    assert event == "collision"
    _, event = four.fly(at(3.0, -2.6, 0.7), BACKWARD)
    assert event == "out_of_region"
    assert four.collides((3.0, 1.7, 0.7)) and not four.collides((3.0, 1.0, 0.7))


def test_cameras(five, four):
    fp = five.footprint(at(3.0, 1.0, 1.0))
    assert fp["width"] == pytest.approx(0.96) and fp["height"] == pytest.approx(0.56)
    assert fp["center"] == pytest.approx((3.0, 1.2256))
    assert five.target_image_cell(at(3.0, 1.0, 1.0, target=(3.0, 1.2256, 0.15))) == (1, 1)
    assert five.target_image_cell(at(3.0, 1.0, 1.0, target=(3.0, 2.0, 0.15))) is None
    assert four.visible_tag(at(3.0, 1.15, 0.7)) == 1
    assert four.visible_tag(at(3.0, 0.55, 0.7)) is None


def test_step_round_trip_and_determinism(five):
    def run(seed):
        rng = Rng(seed)
        s = five.sample_initial_state(rng)
        out = []
        for a in [FORWARD, FORWARD, UP, ROLL_RIGHT, HOVER]:
            s, o, r, t = five.step(s, a, rng)
            out.append((s.position, o, r, t))
        return out

    first = run(5)
    assert first == run(5)
    assert first != run(6)
    _, obs, reward, terminal = first[0]
    assert isinstance(obs, UavObservation) and reward == -2.0 and terminal is False
    assert hash(obs) == hash(UavObservation(obs.cell, obs.tag, obs.target))


def test_observation_probability_sums_over_cells():
    five = paper_model("paper-five-obstacles", 3)
    s = at(3.15, 0.45, 0.75)
    total = sum(
        five.observation_probability(s, HOVER, UavObservation((cx, cy, cz)))
        for cx in range(5, 16)
        for cy in range(-4, 7)
        for cz in range(0, 6)
    )
    assert total == pytest.approx(1.0, abs=1e-9)


def test_core_errors_arrive_as_exceptions(five):
    with pytest.raises(ModelError, match="action 9 is out of range: the model has 7 actions"):
        five.step(at(3.0, 0.55, 0.7), 9, Rng(1))
    with pytest.raises(ScenarioError, match="no number 7"):
        UavModel(Scenario.builtin("paper-five-obstacles"), 7)
    with pytest.raises(ScenarioError, match=r"<string>: rewards.discount: must be in \(0, 1\]"):
        Scenario.from_toml(Scenario.builtin("paper-five-obstacles").to_toml().replace("discount = 0.97", "discount = 2.0"))
    # A KeyError once, while the docs promise ScenarioError.
    with pytest.raises(ScenarioError, match="Scenario.builtin: name: no built-in scenario `nope`"):
        Scenario.builtin("nope")


def test_target_as_coordinates():
    m = UavModel(Scenario.builtin("paper-five-obstacles"), (2.0, 6.0, 0.15))
    assert m.target_mean == (2.0, 6.0, 0.15)
    with pytest.raises(ScenarioError, match="outside the flying region"):
        UavModel(Scenario.builtin("paper-five-obstacles"), (20.0, 6.0, 0.15))


def test_target_inside_an_obstacle_is_refused_as_in_a_file():
    with pytest.raises(ScenarioError, match="target: .* is inside obstacle `B-pillar`"):
        UavModel(Scenario.builtin("paper-five-obstacles"), target=(3.0, 2.4, 0.5))


def test_uav_belief_update_keeps_consistent_particles():
    four = paper_model("paper-four-obstacles-tags")
    rng = Rng(3)
    b0 = ParticleBelief.initial(four, 2000, rng)
    assert len(b0) == 2000
    # Fly forward from a known state; the observation carries the tag fix.
    truth, obs, _, _ = four.step(at(3.0, 0.55, 0.7), FORWARD, Rng(4))
    b1, stats = b0.update(FORWARD, obs, rng, n=500)
    assert stats["accepted"] == 500 and len(b1) == 500
    for p in b1.particles():
        assert four.observation_probability(p, FORWARD, obs) > 0.0
    b2, _ = b0.update(FORWARD, obs, rng, n=500, method="importance")
    assert len(b2) == 500


def test_the_drift_model_has_no_likelihood_and_says_so(four):
    """Its observation depends on the state an action started from: no p(o | s', a), and the
    importance update names what is missing instead of aborting Python."""
    truth, obs, _, _ = four.step(at(3.0, 0.55, 0.7), FORWARD, Rng(4))
    assert four.observation_probability(truth, FORWARD, obs) is None
    with pytest.raises(ModelError, match="does not provide an observation likelihood"):
        ParticleBelief.initial(four, 100, Rng(3)).update(FORWARD, obs, Rng(3), n=50, method="importance")


def test_a_uav_state_keeps_its_odometry_through_python(five):
    """A state through Python and back steps as the core's own: the dead reckoning's error and
    the biases survive the round trip (they were dropped, and a Python loop flew without them)."""
    state = five.sample_initial_state(Rng(7))
    assert state.velocity_bias != (0.0, 0.0) and state.odometry_error != (0.0, 0.0)
    copy = UavState(
        state.position,
        state.heading,
        state.target,
        odometry_error=state.odometry_error,
        velocity_bias=state.velocity_bias,
        heading_bias=state.heading_bias,
        since_fix=state.since_fix,
        fixed_at=state.fixed_at,
    )
    assert copy == state
    assert five.step(copy, FORWARD, Rng(8))[0] == five.step(state, FORWARD, Rng(8))[0]
    copy.velocity_bias = (0.0, 0.0)
    assert copy != state


class PythonTiger:
    """Tiger in Python: state 0 = tiger left, 1 = right; actions listen, open-left, open-right."""

    num_actions = 3
    discount = 0.95
    reward_range = (-100.0, 10.0)

    def initial_state(self, rng):
        return rng.integer(2)

    def step(self, state, action, rng):
        if action == 0:
            heard = state if rng.uniform() < 0.85 else 1 - state
            return state, ("heard", heard), -1.0, False
        opened_tiger = (action == 1) == (state == 0)
        return rng.integer(2), ("reset", None), -100.0 if opened_tiger else 10.0, False

    def observation_probability(self, next_state, action, observation):
        if action != 0:
            return 1.0 if observation == ("reset", None) else 0.0
        return 0.85 if observation == ("heard", next_state) else 0.15


def tiger_left(belief) -> float:
    ps = belief.particles()
    return sum(1 for s in ps if s == 0) / len(ps)


@pytest.mark.parametrize("method", ["rejection", "importance"])
def test_python_model_belief_follows_bayes(method):
    rng = Rng(11)
    model = PythonTiger()
    b = ParticleBelief.initial(model, 4000, rng)
    b, _ = b.update(0, ("heard", 0), rng, method=method)
    assert tiger_left(b) == pytest.approx(0.85, abs=0.03)
    b, _ = b.update(0, ("heard", 0), rng, method=method)
    assert tiger_left(b) == pytest.approx(0.85**2 / (0.85**2 + 0.15**2), abs=0.02)


def test_python_model_same_seed_same_belief():
    def run():
        rng = Rng(2)
        b = ParticleBelief.initial(PythonTiger(), 300, rng)
        b, _ = b.update(0, ("heard", 1), rng)
        return b.particles()

    assert run() == run()


def test_python_model_errors_are_named():
    class Broken(PythonTiger):
        def step(self, state, action, rng):
            raise ZeroDivisionError("boom")

    b = ParticleBelief.initial(Broken(), 10, Rng(1))
    with pytest.raises(ModelError, match="`step` failed: ZeroDivisionError: boom"):
        b.update(0, ("heard", 0), Rng(1))

    class NoDiscount:
        num_actions = 2
        reward_range = (0.0, 1.0)

    with pytest.raises(TypeError, match="`discount` must be a float attribute"):
        ParticleBelief.initial(NoDiscount(), 10, Rng(1))


def test_impossible_observation_is_an_error_not_a_crash():
    with pytest.raises(ModelError, match="the belief has no particles"):
        ParticleBelief.initial(PythonTiger(), 50, Rng(1)).update(0, ("never", 7), Rng(1), max_attempts=200)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda m: Rng(-1), "seed"),
        (lambda m: Rng(1).integer(-1), "n"),
        (lambda m: ParticleBelief.initial(m, -1, Rng(1)), "n"),
        (lambda m: ParticleBelief.initial(m, 10, Rng(1)).update(-1, UavObservation((0, 0, 0)), Rng(1)), "action"),
        (lambda m: m.tag_center(-1), "id"),
        (lambda m: m.tag_center(2**40), "id"),
        (lambda m: m.image_cell_angles((-1, 0)), r"cell\[0\]"),
        (lambda m: m.step(at(3.0, 0.55, 0.7), -1, Rng(1)), "action"),
        (lambda m: UavObservation((0, 0, 0), tag=-5), "tag"),
        (lambda m: UavObservation((0, 0, 0), target=(0, 70000)), r"target\[1\]"),
        (lambda m: ubnav._core.run_episode("tiger", particles=-1), "particles"),
        (lambda m: ubnav._core.run_episode("tiger", seed=-1), "seed"),
        (lambda m: ubnav._core.simulate_mission(Scenario.builtin("paper-five-obstacles"), (5.0, 1.0, 0.15), threads=-1), "threads"),
    ],
)
def test_negative_or_huge_ints_are_errors_naming_the_argument(five, call, name):
    # These raised a bare "OverflowError: can't convert negative int to unsigned".
    with pytest.raises(ValueError, match=rf"^{name} must be an integer from"):
        call(five)


def test_wrong_values_of_the_api_are_refused(five):
    for sd in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="sd must be a finite number >= 0"):
            Rng(1).normal(0.0, sd)
    with pytest.raises(ValueError, match="mean must be a finite number"):
        Rng(1).normal(math.nan, 1.0)
    with pytest.raises(ValueError, match="n must be at least 1"):
        ParticleBelief.initial(five, 0, Rng(1))
    with pytest.raises(ValueError, match=r"cell \[99, 99\] is outside the 3 × 3 image grid"):
        five.image_cell_angles((99, 99))
    with pytest.raises(TypeError, match="seed must be an integer, got 1.5"):
        Rng(1.5)
    assert UavModel(Scenario.builtin("paper-five-obstacles"), 3).target_mean == (5.0, 6.0, 0.15)
    with pytest.raises(ValueError, match="target must be an integer from 0"):
        UavModel(Scenario.builtin("paper-five-obstacles"), -1)


def test_the_simulated_vehicle_refuses_bad_starts_ticks_and_commands():
    scenario = Scenario.builtin("paper-five-obstacles")
    with pytest.raises(ValueError, match="outside the flying region"):
        ubnav._core.SimVehicle(scenario, (-5.0, 0.55, 0.7), 1.57, (5.0, 6.0, 0.15), 1)
    v = ubnav._core.SimVehicle(scenario, (3.0, 0.55, 0.7), 1.57, (5.0, 6.0, 0.15), 1)
    for dt in (-1.0, math.nan):
        with pytest.raises(ubnav.VehicleError, match="tick dt must be 0 or else it must be a positive number of seconds"):
            v.tick(dt)
    with pytest.raises(ubnav.VehicleError, match="command pitch_rate must be a finite number"):
        v.send(math.nan, 0.0, 0.0, 0.0)
    assert all(math.isfinite(x) for x in v.truth())
    v.tick(0.0)  # reads the sensors, as the fake PX4 does at connection
