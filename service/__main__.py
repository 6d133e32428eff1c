"""``python -m service`` is the ``detour`` command (for environments without the console script)."""

from .cli import main

raise SystemExit(main())
