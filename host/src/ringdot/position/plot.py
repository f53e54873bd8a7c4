"""Small plotting helper: save a matplotlib figure (Agg backend) as PNG atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any


def save_figure_atomic(fig: Any, path: str | os.PathLike, dpi: int = 120) -> None:
    """Write ``fig`` to ``path`` as PNG through a temporary file and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=".png", dir=path.parent if str(path.parent) else "."
    )
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi, format="png")
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
