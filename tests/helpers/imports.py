"""What a piece of code loads, measured in a fresh interpreter."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def loaded_after(code: str) -> set[str]:
    """Top-level packages in sys.modules after running ``code`` in a fresh interpreter."""
    probe = (
        textwrap.dedent(code)
        + "\nimport sys\nprint(' '.join(sorted({m.split('.')[0] for m in sys.modules})))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=300
    )
    return set(out.stdout.split())


HEAVY = {"torch", "sklearn", "scipy", "xarray", "pandas", "numba", "matplotlib"}
