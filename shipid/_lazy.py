"""Lazy re-exports for the packages of shipid (PEP 562).

A package's ``__init__`` names the public names of its modules without importing them, so that
``import shipid`` or ``from shipid.records import Record`` loads only what it uses (scikit-learn,
python-control and matplotlib are imported by the modules that need them, when first used), and
no package ``__init__`` can make an import cycle.
"""
from __future__ import annotations

import importlib
import sys

__all__ = ["exports"]


def exports(package: str, names: dict):
    """``(__all__, __getattr__, __dir__)`` of ``package`` for ``names``: {public name: module}.

    ``module`` is relative to the package (``"record"`` for ``shipid.records.record``); a name is
    imported from it on first access and kept in the package's namespace.
    """
    def __getattr__(name):
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__():
        return sorted(set(names) | set(vars(sys.modules[package])))

    return sorted(names), __getattr__, __dir__
