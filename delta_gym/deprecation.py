"""Aliases of moved modules: the old import path keeps working for one release and warns."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from types import ModuleType


def moved(old_name: str, new: ModuleType) -> tuple[Callable[[str], object], Callable[[], list[str]], list[str]]:
    """Warn that ``old_name`` moved to ``new`` and return the alias module's ``__getattr__``,
    ``__dir__`` and ``__all__``, which resolve every name in ``new``."""
    warnings.warn(
        f"{old_name} is deprecated: it moved to {new.__name__}; import it from there "
        "(the old path goes in the next release)",
        DeprecationWarning,
        stacklevel=3,
    )

    def __getattr__(name: str) -> object:
        return getattr(new, name)

    def __dir__() -> list[str]:
        return dir(new)

    public = getattr(new, "__all__", None) or [n for n in vars(new) if not n.startswith("_")]
    return __getattr__, __dir__, list(public)
