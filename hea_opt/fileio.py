"""Files written whole or not at all.

Every file the package writes for a user (CSV, TOML, figures) goes through
:func:`atomic_write`: the content is written to a temporary file beside the
target and renamed into place, so a crash or a refused input never leaves a
partial file behind that could pass for a whole one. (Run logs are the
exception: they are streamed and flushed as they grow, see ``hea_opt.rig.log``.)
The numeric CSVs people give the package are read by :func:`read_numeric_csv`,
whose every refusal names the field and the line.
"""

from __future__ import annotations

import math
import os
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError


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


@dataclass(frozen=True)
class CsvTable:
    """A numeric CSV as read by :func:`read_numeric_csv`.

    ``columns`` maps each header name to its values; ``lines`` holds the file's
    line number of every data row (blank lines are skipped), for error messages.
    """

    path: Path
    header: tuple[str, ...]
    columns: dict[str, NDArray[np.float64]]
    lines: NDArray[np.int64]

    def require_increasing(self, column: str, field: str) -> None:
        """Refuse (naming the line) a column that is not strictly increasing."""
        d = np.diff(self.columns[column])
        if np.any(d <= 0):
            j = int(np.argmax(d <= 0)) + 1
            raise InvalidInputError(
                field, f"{self.path} line {self.lines[j]}: {column} must be strictly increasing"
            )


def read_numeric_csv(
    path: str | Path,
    field: str,
    required: Sequence[str],
    optional: Sequence[str] = (),
) -> CsvTable:
    """Read a CSV of finite numbers with a header; every problem names ``field`` and the line.

    Refused: a missing, unknown or repeated column, a row of the wrong length, a
    field that is not a finite number, an empty file or one without data rows.
    """
    import csv

    p = Path(path)
    try:
        fh = p.open(newline="")
    except OSError as exc:
        raise InvalidInputError(field, f"cannot read {p}: {exc}") from exc
    with fh:
        reader = csv.reader(fh)
        try:
            try:
                header = tuple(h.strip() for h in next(reader))
            except StopIteration:
                raise InvalidInputError(field, f"{p}: empty file") from None
            for col in required:
                if col not in header:
                    raise InvalidInputError(field, f"{p} line 1: missing column {col!r}")
            for col in header:
                if col not in required and col not in optional:
                    raise InvalidInputError(field, f"{p} line 1: unknown column {col!r}")
            if len(set(header)) != len(header):
                raise InvalidInputError(field, f"{p} line 1: a column appears twice")
            values: dict[str, list[float]] = {c: [] for c in header}
            lines: list[int] = []
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) != len(header):
                    raise InvalidInputError(
                        field, f"{p} line {lineno}: expected {len(header)} fields, got {len(row)}"
                    )
                for name, raw in zip(header, row, strict=True):
                    s = raw.strip()
                    try:
                        v = float(s)
                    except ValueError:
                        raise InvalidInputError(
                            field, f"{p} line {lineno}: {name} is not a number: {s!r}"
                        ) from None
                    if not math.isfinite(v):
                        raise InvalidInputError(
                            field, f"{p} line {lineno}: {name} must be finite, got {s!r}"
                        )
                    values[name].append(v)
                lines.append(lineno)
        except csv.Error as exc:
            raise InvalidInputError(field, f"{p} line {reader.line_num}: {exc}") from None
        except UnicodeDecodeError as exc:
            raise InvalidInputError(field, f"{p}: not a text file ({exc.reason})") from None
    if not lines:
        raise InvalidInputError(field, f"{p}: no data rows")
    return CsvTable(
        p,
        header,
        {k: np.array(v, dtype=np.float64) for k, v in values.items()},
        np.array(lines, dtype=np.int64),
    )
