"""A registry of named factories, filled by plugin hooks."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from plugins.errors import DuplicateNameError, InvalidValueError, UnknownNameError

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
        """Call the factory of ``name`` with keyword arguments."""
        factory = self.get(name)
        if not callable(factory):
            raise InvalidValueError(self.kind, name, "a callable factory")
        return factory(**kwargs)

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[RegistryEntry[T]]:
        return iter(self._entries[n] for n in self.names())

    def __len__(self) -> int:
        return len(self._entries)
