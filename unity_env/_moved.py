"""What a module that moved leaves at its old name: the new module's names, and a
DeprecationWarning that names where it went (the modules moved on 2026-12-25, issue 58)."""

from __future__ import annotations

import importlib
import warnings
from typing import Any


def moved(old: str, new: str, namespace: dict[str, Any]) -> None:
    """Fill ``namespace`` (the old module's globals) with module ``new``'s names, and warn the
    code that imported ``old``."""
    warnings.warn(f"{old} moved to {new}; import that instead", DeprecationWarning, stacklevel=3)
    names = vars(importlib.import_module(new))
    namespace.update({k: v for k, v in names.items() if not k.startswith("__")})
