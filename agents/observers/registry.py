"""The observer registry: ``register_observer(name, cls)`` and the live views of its names.

An observer is one class, and everything the package needs to know about it is declared on that
class (see :class:`~agents.observers.base.Observer`): its tuning rules, the option a law's robust
gain goes to, its transfer function, its tuning rule's bandwidth, how its noise gain is computed.
Nothing outside the observer's own module dispatches on its name: the laws, the analysis and the
evaluation read those attributes from :func:`observer_class`.

:data:`agents.observers.NAMES` is a live, read-only view of this registry: an observer registered
after import (``register_observer("mine", MyObserver)``) shows up in it, in every module that
imported it.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Sequence
from typing import Any

_REGISTRY: dict[str, type] = {}
_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")


def register_observer(name: str, cls: type, *, replace: bool = False) -> type:
    """Register ``cls`` under ``name`` for :func:`agents.observers.make` and ``NAMES``.

    ``cls`` is built as ``cls(nominal_model, dt, lambda_d, tuning, **options)`` and follows the
    protocol of :class:`~agents.observers.base.Observer` (a subclass of it inherits every
    declaration with a default). Its ``name`` attribute is set to ``name``.

    Args:
        name: Lower-case identifier, e.g. ``"eso"``.
        cls: The observer class.
        replace: Allow replacing an observer already registered under ``name``.

    Returns:
        ``cls``, so that the call may decorate a class.

    Raises:
        TypeError: If ``cls`` is not a class with ``reset`` and ``update``.
        ValueError: For a malformed name, or one registered already without ``replace=True``.
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"observer name must be a lower-case identifier, got {name!r}")
    if not isinstance(cls, type) or not all(
        callable(getattr(cls, m, None)) for m in ("reset", "update")
    ):
        raise TypeError(f"observer {name!r} must be a class with reset() and update(), got {cls!r}")
    if name in _REGISTRY and _REGISTRY[name] is not cls and not replace:
        raise ValueError(
            f"observer {name!r} is registered already ({_REGISTRY[name].__name__}): pass "
            "replace=True to replace it"
        )
    cls.name = name  # type: ignore[attr-defined]
    _REGISTRY[name] = cls
    return cls


def unregister_observer(name: str) -> None:
    """Remove ``name`` from the registry (for tests that register a toy observer)."""
    _REGISTRY.pop(name, None)


def observer_class(name: str) -> Any:
    """The class registered under ``name``.

    Raises:
        TypeError: For a name that is not a string.
        ValueError: For an unknown name, listing the known ones.
    """
    if not isinstance(name, str):
        raise TypeError(f"observer name must be a string, one of {NAMES}, got {name!r}")
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown observer {name!r}: choose one of {NAMES}") from None


class RegistryNames(Sequence[str]):
    """A read-only, live tuple-like view of the registered names that pass ``keep``.

    It compares equal to the tuple of its names, prints as that tuple, and ``+`` gives a tuple.
    """

    def __init__(self, keep: Callable[[type], bool] = lambda cls: True) -> None:
        self._keep = keep

    def _names(self) -> tuple[str, ...]:
        return tuple(name for name, cls in _REGISTRY.items() if self._keep(cls))

    def __getitem__(self, index: Any) -> Any:
        return self._names()[index]

    def __len__(self) -> int:
        return len(self._names())

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __contains__(self, value: object) -> bool:
        return value in self._names()

    def __eq__(self, other: object) -> bool:
        if isinstance(other, RegistryNames):
            other = other._names()
        return self._names() == other

    def __hash__(self) -> int:
        return hash(self._names())

    def __add__(self, other: Sequence[str]) -> tuple[str, ...]:
        return self._names() + tuple(other)

    def __radd__(self, other: Sequence[str]) -> tuple[str, ...]:
        return tuple(other) + self._names()

    def __repr__(self) -> str:
        return repr(self._names())


#: Every registered observer's name, in registration order.
NAMES = RegistryNames()

#: The linear ones with a rational transfer function (``cls.linear``).
LINEAR_NAMES = RegistryNames(lambda cls: bool(getattr(cls, "linear", False)))
