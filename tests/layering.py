"""Which packages and modules importing some modules pulls in, in a fresh interpreter."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterable


def _loaded(modules: Iterable[str]) -> list[str]:
    """Every module in ``sys.modules`` after ``import``-ing ``modules`` in a fresh subprocess (so
    nothing this test run imported counts)."""
    code = f"import sys, {', '.join(modules)}\nprint(' '.join(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.split()


def imported_packages(modules: Iterable[str], among: Iterable[str]) -> set[str]:
    """The top-level packages of ``among`` that ``import``-ing ``modules`` loads."""
    return {m.split(".")[0] for m in _loaded(modules)} & set(among)


def imported_modules(modules: Iterable[str], among: Iterable[str]) -> set[str]:
    """The modules that ``import``-ing ``modules`` loads among ``among``: each name there stands for
    itself and every module under it (``planner.timing`` for ``planner.timing.sipp`` too)."""
    prefixes = tuple(among)
    return {m for m in _loaded(modules) if any(m == p or m.startswith(p + ".") for p in prefixes)}
