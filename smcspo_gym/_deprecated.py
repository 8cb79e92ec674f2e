"""Old module paths that moved in 0.2: each goes on working for one release, with a warning."""

from __future__ import annotations

import importlib
import sys
import warnings


def alias(old: str, new: str) -> None:
    """Make the module ``old`` the module ``new``, with a ``DeprecationWarning`` naming both.

    The old name is bound to the new module object itself, so every name (private ones too)
    and every monkeypatch behave as before.
    """
    warnings.warn(
        f"{old} moved to {new}; the old path will be removed in the next release",
        DeprecationWarning,
        stacklevel=3,
    )
    sys.modules[old] = importlib.import_module(new)
