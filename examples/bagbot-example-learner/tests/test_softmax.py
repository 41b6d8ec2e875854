"""The example plugin's own test: bagbot's conformance check, and a greedy sanity check."""

from bagbot_example_learner import SoftmaxLearner

from learners.testing import check_learner
from plugins import ActionSpace, TaskState


def test_conformance():
    """SoftmaxLearner passes bagbot's conformance check at two temperatures."""
    check_learner(SoftmaxLearner)
    check_learner(SoftmaxLearner, temperature=1.0)


def test_greedy_follows_the_means():
    """After one good reward the greedy action is that action."""
    learner = SoftmaxLearner(seed=0)
    space = ActionSpace.default(TaskState.OPENED)
    learner.update(
        TaskState.OPENED,
        space,
        4,
        0.9,
        TaskState.OBJECT_IN_OPENING,
        ActionSpace.default(TaskState.OBJECT_IN_OPENING),
    )
    assert learner.greedy(TaskState.OPENED, space) == 4
