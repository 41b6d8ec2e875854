"""Properties of every built-in learner over arbitrary transition sequences (hypothesis)."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import learners.plugin
from learners.persistence import dumps, loads
from learners.pi_learning import PiLearner
from plugins import ACTIVE_STATES, ActionSpace, TaskState, load_plugins

REGISTRY = load_plugins([("bagbot.learners", learners.plugin)], autoload=False).learners
SPACES = {s: ActionSpace(s, 3, 2) for s in ACTIVE_STATES}
ALL_STATES = list(TaskState)

transitions = st.lists(
    st.tuples(
        st.sampled_from(ACTIVE_STATES),
        st.integers(0, 5),
        st.floats(-0.1, 1.0, allow_nan=False),
        st.sampled_from(ALL_STATES),
    ),
    max_size=40,
)


def _feed(learner, steps):
    for state, action, reward, next_state in steps:
        learner.update(
            state,
            SPACES[state],
            action,
            reward,
            next_state,
            None if next_state.is_terminal else SPACES[next_state],
        )


@pytest.mark.parametrize("name", REGISTRY.names())
@settings(max_examples=40, deadline=None)
@given(steps=transitions, seed=st.integers(0, 2**32 - 1))
def test_json_round_trip_after_any_sequence(name, steps, seed):
    """After any transitions the JSON round trip restores the state and the next choices."""
    learner = REGISTRY.create(name, seed=seed)
    _feed(learner, steps)
    restored = loads(dumps(learner), REGISTRY)
    assert restored.state_dict() == learner.state_dict()
    for state in ACTIVE_STATES:
        assert restored.select(state, SPACES[state]) == learner.select(
            state, SPACES[state]
        )
        assert restored.greedy(state, SPACES[state]) == learner.greedy(
            state, SPACES[state]
        )


@settings(max_examples=60, deadline=None)
@given(steps=transitions)
def test_mean_rule_is_the_sample_mean(steps):
    """With the `mean` rule, Pi(s, a) is the average of the rewards of (s, a), m their count."""
    learner = PiLearner(seed=0)
    _feed(learner, steps)
    for state in ACTIVE_STATES:
        rewards = {}
        for s, a, r, _ in steps:
            if s == state:
                rewards.setdefault(a, []).append(r)
        pi, visits = learner.table(state, "pi"), learner.table(state, "visits")
        if pi is None:
            assert not rewards
            continue
        for action in range(SPACES[state].size):
            got = rewards.get(action, [])
            assert visits[action] == len(got)
            expected = sum(got) / len(got) if got else 0.0
            assert pi[action] == pytest.approx(expected, abs=1e-9)
        assert learner.steps_in(state) == sum(len(v) for v in rewards.values())
