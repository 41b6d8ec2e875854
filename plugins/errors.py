"""The project exception hierarchy: one base, specific subclasses carrying data.

Every error bagbot raises on purpose derives from :class:`BagbotError`, so a
caller (the CLI above all) can catch the family in one place and print a single
line. Each subclass keeps the offending values as attributes, so tests and
programs can inspect them instead of parsing messages.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any


def _rebuild(cls: type, args: tuple[Any, ...], state: dict[str, Any]) -> BagbotError:
    """Unpickle a :class:`BagbotError` without calling its ``__init__``."""
    error = cls.__new__(cls)
    Exception.__init__(error, *args)
    error.__dict__.update(state)
    return error


class BagbotError(Exception):
    """Base of every error raised on purpose by bagbot.

    Errors pickle whole (message and attributes) whatever their ``__init__``
    takes, so one raised in a worker process (a sweep's pool, a Ray task)
    reaches the caller as itself, not as a broken pool.
    """

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (type(self), self.args, dict(self.__dict__)))


class InvalidValueError(BagbotError, ValueError):
    """A value is outside what is accepted.

    Attributes:
        name: Name of the parameter or field.
        value: The offending value.
        expected: Human-readable description of what is accepted.
    """

    def __init__(self, name: str, value: Any, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name}={value!r} is invalid: expected {expected}")


class FileValueError(InvalidValueError):
    """An out-of-range value read from a file: an InvalidValueError that names the file.

    Attributes:
        source: The file (and table) the value was read from, e.g. "c.toml [cell]".
        name, value, expected: As :class:`InvalidValueError`'s.
    """

    def __init__(
        self, source: str, name: str, value: Any, expected: str, shown: str = ""
    ) -> None:
        super().__init__(name, value, expected)
        self.source = source
        # the value as the file holds it (TOML's true, [9]), else its repr
        text = shown or repr(value)
        Exception.__init__(
            self, f"{source}: {name}: {text} is invalid: expected {expected}"
        )


class FlagUsageError(InvalidValueError):
    """A command-line flag that is missing, or given where it does not belong.

    An InvalidValueError (a bad input, exit 2) whose message is the flag and
    the rule it breaks, e.g. "--table cannot be given with --colours".

    Attributes:
        name: The flag.
        value: Its value as given (None when it is missing).
        expected: The rule, as the message states it.
    """

    def __init__(self, flag: str, rule: str, value: Any = None) -> None:
        super().__init__(flag, value, rule)
        Exception.__init__(self, f"{flag} {rule}")


class UnknownNameError(BagbotError, KeyError):
    """A name was looked up in a registry that does not hold it.

    Attributes:
        kind: What kind of thing was looked up ("learner", "camera", ...).
        name: The name asked for.
        known: The names that are registered.
    """

    def __init__(self, kind: str, name: str, known: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.known = tuple(sorted(known))
        choices = ", ".join(self.known) if self.known else "(none registered)"
        super().__init__(f"unknown {kind} {name!r}; known {kind}s: {choices}")

    def __str__(self) -> str:  # KeyError would quote the message otherwise
        return str(self.args[0])


class DuplicateNameError(BagbotError):
    """Two plugins registered the same name in one registry."""

    def __init__(self, kind: str, name: str, first: str, second: str) -> None:
        self.kind = kind
        self.name = name
        self.first = first
        self.second = second
        super().__init__(
            f"{kind} {name!r} registered twice: by {first!r} and by {second!r}"
        )


class TerminalStateError(BagbotError):
    """Actions were asked for in a terminal state (s4 SUCCESS or s5 FAILURE)."""

    def __init__(self, state: Any) -> None:
        self.state = state
        super().__init__(
            f"state {state} is terminal: it affords no actions "
            "(only s0, s1, s2 and s3 have action spaces)"
        )


class ActionIndexError(BagbotError, IndexError):
    """An action index lies outside the action space of its state."""

    def __init__(self, index: Any, size: int, state: Any) -> None:
        self.index = index
        self.size = size
        self.state = state
        super().__init__(
            f"action index {index!r} is outside the action space of {state}: "
            f"expected an integer in [0, {size - 1}]"
        )


class StateFileError(BagbotError):
    """A saved learner, checkpoint or log file cannot be used.

    Attributes:
        path: The file (or "<memory>" for an in-memory document).
        reason: What is wrong with it.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"cannot load {path}: {reason}")


class ConfigError(BagbotError):
    """A configuration file or section is broken.

    Attributes:
        source: File or section the error comes from.
        key: The offending key, if one.
        reason: What is wrong.
    """

    def __init__(self, source: str, reason: str, key: str | None = None) -> None:
        self.source = source
        self.key = key
        self.reason = reason
        where = f"{source}: {key}" if key else source
        super().__init__(f"bad configuration in {where}: {reason}")


class PluginError(BagbotError):
    """A plugin failed to load or registered something malformed."""

    def __init__(self, plugin: str, reason: str) -> None:
        self.plugin = plugin
        self.reason = reason
        super().__init__(f"plugin {plugin!r}: {reason}")


def expect_choice(name: str, value: Any, choices: Sequence[Any]) -> None:
    """Raise :class:`InvalidValueError` unless ``value`` is one of ``choices``."""
    if value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise InvalidValueError(name, value, f"one of {listed}")
