"""A registry of named factories, filled by plugin hooks."""

from __future__ import annotations

import inspect
import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from plugins.errors import (
    DuplicateNameError,
    InvalidValueError,
    PluginError,
    UnknownNameError,
)

log = logging.getLogger(__name__)


def _keywords(factory: Callable[..., Any]) -> set[str] | None:
    """The keyword names ``factory`` takes; None when it takes any (``**kwargs``) or cannot tell."""
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return None
    keyword = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return {p.name for p in params if p.kind in keyword}


def _required(factory: Callable[..., Any]) -> set[str]:
    """The keyword names ``factory`` cannot do without (no default); empty when it cannot tell.

    The factory's own signature, not a wrapped one's: a wrapper taking
    ``**kwargs`` may fill in what the wrapped function needs.
    """
    try:
        params = inspect.signature(factory, follow_wrapped=False).parameters.values()
    except (TypeError, ValueError):
        return set()
    keyword = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return {
        p.name
        for p in params
        if p.kind in keyword and p.default is inspect.Parameter.empty
    }


T = TypeVar("T")


@dataclass(frozen=True)
class RegistryEntry(Generic[T]):
    """One registered thing.

    Attributes:
        name: The name users pick it by.
        factory: The callable (or value) that was registered.
        description: One line for listings.
        provider: The distribution (or plugin) that registered it.
    """

    name: str
    factory: T
    description: str
    provider: str


class Registry(Generic[T]):
    """Named factories of one kind; unknown names list the known ones."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, RegistryEntry[T]] = {}

    def add(
        self, name: str, factory: T, description: str = "", provider: str = "?"
    ) -> None:
        """Register ``factory`` under ``name``; a name may be taken once."""
        if not isinstance(name, str) or not name.strip():
            raise InvalidValueError(f"{self.kind} name", name, "a non-empty string")
        if name in self._entries:
            raise DuplicateNameError(
                self.kind, name, self._entries[name].provider, provider
            )
        self._entries[name] = RegistryEntry(name, factory, description, provider)

    def bound(self, provider: str) -> Callable[..., None]:
        """A ``register(name, factory, description=...)`` bound to a provider."""

        def register(name: str, factory: T, description: str = "") -> None:
            self.add(name, factory, description=description, provider=provider)

        return register

    def entry(self, name: str) -> RegistryEntry[T]:
        """The entry of ``name``; raises UnknownNameError listing known names."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise UnknownNameError(self.kind, str(name), self._entries) from None

    def get(self, name: str) -> T:
        """The factory registered as ``name``."""
        return self.entry(name).factory

    def create(self, name: str, **kwargs: Any) -> Any:
        """Call the factory of ``name`` with keyword arguments.

        A keyword the factory does not take is a :class:`PluginError` naming
        it and the ones it does take, whether the factory's signature says so
        or the factory raises TypeError itself (a plugin's settings class).
        """
        factory = self.get(name)
        if not callable(factory):
            raise InvalidValueError(self.kind, name, "a callable factory")
        accepted = _keywords(factory)
        if accepted is not None:
            unknown = sorted(set(kwargs) - accepted)
            if unknown:
                raise PluginError(
                    self.entry(name).provider,
                    f"{self.kind} {name!r} does not take the option(s) "
                    f"{', '.join(unknown)}; it takes: {', '.join(sorted(accepted)) or 'none'}",
                )
        missing = sorted(_required(factory) - set(kwargs))
        if missing:  # named here, not as a Python TypeError about __init__
            raise PluginError(
                self.entry(name).provider,
                f"{self.kind} {name!r} needs the option(s) {', '.join(missing)}; "
                f"given: {', '.join(sorted(kwargs)) or 'none'}",
            )
        try:
            return factory(**kwargs)
        except TypeError as exc:
            log.debug("%s %r factory raised TypeError", self.kind, name, exc_info=True)
            raise PluginError(
                self.entry(name).provider,
                f"{self.kind} {name!r} refused the options {sorted(kwargs)}: {exc}",
            ) from exc

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[RegistryEntry[T]]:
        return iter(self._entries[n] for n in self.names())

    def __len__(self) -> int:
        return len(self._entries)
