"""Files written whole or not at all.

Every file the package writes for a user (CSV, TOML, figures) goes through
:func:`atomic_write`: the content is written to a temporary file beside the
target and renamed into place, so a crash or a refused input never leaves a
partial file behind that could pass for a whole one. (Run logs are the
exception: they are streamed and flushed as they grow, see ``hea_opt.rig.log``.)
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary path beside ``path``, then rename it into place.

    The temporary file is created with the process umask (like ``open``), and
    removed if ``write`` raises.
    """
    target = Path(path)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with tmp.open("xb"):
            pass  # create it with the usual permissions; ``write`` reopens it
        write(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    def write(tmp: Path) -> None:
        tmp.write_text(text)

    atomic_write(path, write)


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> None:
    """Save a matplotlib Figure atomically; the format follows the file's suffix."""
    p = Path(path)
    fmt = p.suffix.lstrip(".").lower() or "png"
    atomic_write(p, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi))


def write_csv_columns(path: str | Path, header: list[str], columns: list[Any]) -> None:
    """Write equal-length numeric columns as CSV (9 significant digits), atomically."""
    import csv

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in zip(*columns, strict=True):
                w.writerow([f"{v:.9g}" for v in row])

    atomic_write(path, write)
