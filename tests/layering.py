"""Which top-level packages importing some modules pulls in, in a fresh interpreter."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterable


def imported_packages(modules: Iterable[str], among: Iterable[str]) -> set[str]:
    """The packages of ``among`` that ``import``-ing ``modules`` loads (a fresh subprocess, so
    nothing this test run imported counts)."""
    code = (
        f"import sys, {', '.join(modules)}\n"
        "print(' '.join({m.split('.')[0] for m in sys.modules}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split()) & set(among)
