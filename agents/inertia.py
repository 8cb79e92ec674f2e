"""``I(q)``, its Cholesky factor, ``I(q)^-1 b`` and ``I(q) a``, computed once per ``q``.

In one control step the env (for ``info["perturbation"]``), the law (``u = I(q) a``, eq. (12))
and an observer fed torques (``v = I(q_prev)^-1 u``) all need the nominal inertia at the same
few positions. An :class:`InertiaSolver` keeps the last :data:`CACHE_SIZE` positions' ``I(q)``
(as rows of plain floats) and, once asked, its Cholesky factor (:mod:`agents.kernel`), keyed by
the exact values of ``q``: the same ``q`` gives the same matrix, computed once.

The nominal models of ``smcspo_gym`` carry one each (their ``solve(q, b)`` and ``solver()``);
:func:`solver_for` gives it, or, for a user's model that has only ``inertia(q)``, a new solver
that factors that matrix with the kernel. The cache assumes what the protocol says: ``I``
depends on ``q`` alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from agents import kernel

#: Positions kept: the env's two ends of a control step, the law's measured one, an observer's.
CACHE_SIZE = 4


class InertiaSolver:
    """The nominal inertia of ``model`` at recent positions, with its factor.

    Args:
        model: Anything with ``n_joints`` and ``inertia(q)``; its ``inertia_rows(q)`` (plain
            floats) is used where it has one.
    """

    def __init__(self, model: Any) -> None:
        self.model = model
        label = getattr(model, "name", None) or type(model).__name__
        self.label = f"nominal model {label!r}: I(q)"
        rows = getattr(model, "inertia_rows", None)
        self._rows_of: Callable[[list[float]], list[list[float]]] = (
            rows if callable(rows) else self._rows_from_inertia
        )
        self._entries: dict[tuple[float, ...], list[Any]] = {}

    def _rows_from_inertia(self, q: list[float]) -> list[list[float]]:
        return np.asarray(self.model.inertia(np.array(q)), dtype=float).tolist()

    def _entry(self, q: Sequence[float] | np.ndarray) -> list[Any]:
        key = tuple(q.tolist() if isinstance(q, np.ndarray) else q)
        entry = self._entries.get(key)
        if entry is None:
            if len(self._entries) >= CACHE_SIZE:
                del self._entries[next(iter(self._entries))]  # the oldest
            entry = [self._rows_of(list(key)), None, None]  # rows, factor, array
            self._entries[key] = entry
        return entry

    def rows(self, q: Sequence[float] | np.ndarray) -> list[list[float]]:
        """``I(q)`` as rows of plain floats (the cached lists: do not modify them)."""
        return self._entry(q)[0]

    def factor(self, q: Sequence[float] | np.ndarray) -> list[list[float]]:
        """The Cholesky factor ``L`` of ``I(q)``, ``L L^T = I(q)``.

        Raises:
            ValueError: If ``I(q)`` is not finite, symmetric and positive definite, naming the
                model.
        """
        entry = self._entry(q)
        if entry[1] is None:
            entry[1] = kernel.cholesky(entry[0], name=self.label)
        return entry[1]

    def solve(self, q: Sequence[float] | np.ndarray, b: Sequence[float]) -> list[float]:
        """``I(q)^-1 b`` by the cached factor (plain floats)."""
        return kernel.cho_solve(self.factor(q), b, name=self.label)

    def matvec(self, q: Sequence[float] | np.ndarray, a: Sequence[float]) -> list[float]:
        """``I(q) a`` (plain floats), each row summed from 0.0 left to right."""
        return kernel.matvec(self._entry(q)[0], a)

    def product(self, q: Sequence[float] | np.ndarray, a: Sequence[float]) -> np.ndarray:
        """``I(q) a`` as a new array, by numpy's ``dot`` on the cached array of ``I(q)``.

        The laws' torque ``u = I(q) a`` (eq. (12)). It is the BLAS product the laws have always
        used, so their torques keep their bits: BLAS sums in its own order (with fused
        multiply-adds), which :meth:`matvec` does not reproduce, and a closed loop with a
        quantised encoder turns a last-bit change into a count flipped seconds later.
        """
        entry = self._entry(q)
        if entry[2] is None:
            entry[2] = np.array(entry[0])
        return entry[2].dot(a)

    def clear(self) -> None:
        """Forget every cached position."""
        self._entries.clear()


def solver_for(model: Any) -> InertiaSolver:
    """The model's own :class:`InertiaSolver` (``model.solver()``), or a new one for it.

    A model of ``smcspo_gym`` shares its solver, and so its cache, between the env, the laws and
    the observers; any other model with ``inertia(q)`` gets its own.
    """
    own = getattr(model, "solver", None)
    if callable(own):
        solver = own()
        if isinstance(solver, InertiaSolver):
            return solver
    return InertiaSolver(model)


__all__ = ["CACHE_SIZE", "InertiaSolver", "solver_for"]
