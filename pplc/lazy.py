"""Lazy package exports (PEP 562): a package names its public objects without importing them.

Declaring a stage or reading parameters must not load torch or compile the
plant's numba kernels; packages whose modules do (``pplc.dynamics``,
``pplc.plant``) export their names through :func:`exports`.
"""

from __future__ import annotations

import importlib


def exports(package: str, where: dict[str, str]):
    """A module ``__getattr__`` that imports ``package.<where[name]>`` on first use of ``name``."""

    def __getattr__(name: str):
        if name in where:
            return getattr(importlib.import_module(f"{package}.{where[name]}"), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
