"""Task states, primitives and the affordance rules Psi."""

import pytest

from plugins import (
    AFFORDANCES,
    InvalidValueError,
    Primitive,
    TaskState,
    TerminalStateError,
    affordance,
    parse_pair,
)


def test_states_have_paper_indices_and_labels():
    """s0..s5 carry the paper's indices and short labels."""
    assert [s.label for s in TaskState] == ["s0", "s1", "s2", "s3", "s4", "s5"]
    assert TaskState.SUCCESS.is_terminal and TaskState.FAILURE.is_terminal
    assert not TaskState.OPENED.is_terminal


@pytest.mark.parametrize("text", ["s2", "S2", 2, "OPENED", "opened", TaskState.OPENED])
def test_state_parse_accepts_forms(text):
    """A state parses from its label, index or name."""
    assert TaskState.parse(text) is TaskState.OPENED


@pytest.mark.parametrize("bad", ["s9", -1, 6, "open", None, 2.0, True])
def test_state_parse_rejects_bad(bad):
    """Unknown states raise InvalidValueError naming the value."""
    with pytest.raises(InvalidValueError) as info:
        TaskState.parse(bad)
    assert info.value.value == bad


def test_affordances_follow_psi_with_close_for_s3():
    """Psi pairs each active state with its primitives; s3 uses CLOSE."""
    assert AFFORDANCES[TaskState.FOLDED] == (Primitive.GRASP, Primitive.LIFT)
    assert AFFORDANCES[TaskState.EXPANDED] == (Primitive.SCRATCH, Primitive.DRAG)
    assert AFFORDANCES[TaskState.OPENED] == (Primitive.PICK, Primitive.PLACE)
    assert affordance(TaskState.OBJECT_IN_OPENING) == (
        Primitive.CLOSE,
        Primitive.CARRY,
    )


@pytest.mark.parametrize("state", [TaskState.SUCCESS, TaskState.FAILURE])
def test_terminal_states_afford_nothing(state):
    """Asking for actions in s4 or s5 raises TerminalStateError."""
    with pytest.raises(TerminalStateError) as info:
        affordance(state)
    assert info.value.state is state


def test_parse_pair():
    """Pairs must be in Phi; single primitives parse alone."""
    assert parse_pair("grasp+lift") == (Primitive.GRASP, Primitive.LIFT)
    assert parse_pair("DRAG") == (Primitive.DRAG, None)
    with pytest.raises(InvalidValueError):
        parse_pair("grasp+carry")
    with pytest.raises(InvalidValueError):
        parse_pair("jump")
