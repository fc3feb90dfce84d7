"""The run log: one CSV row per control step, flushed at least every 100 ms.

Columns (the MPC issue's row format)::

    t_s,angle_ref_deg,stiffness_ref,angle_deg,stiffness_est,p1_cmd_kpa,p2_cmd_kpa,p1_kpa,p2_kpa,solve_ms,status

The file is flushed to the operating system whenever 100 ms of wall time have
passed since the last flush (and on close), so killing the process loses at most
the rows of the last 100 ms; a partial last line is the only damage possible.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TextIO

from hea_opt.errors import InvalidInputError

COLUMNS = (
    "t_s",
    "angle_ref_deg",
    "stiffness_ref",
    "angle_deg",
    "stiffness_est",
    "p1_cmd_kpa",
    "p2_cmd_kpa",
    "p1_kpa",
    "p2_kpa",
    "solve_ms",
    "status",
)


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.9g}"
    return str(v)


class RunLogWriter:
    """Append rows to a run log.

    Parameters
    ----------
    path
        CSV file (created or truncated; the header is flushed at once).
    flush_interval
        Longest wall time between flushes [s]; default 0.1.
    wall
        Wall clock used for the flush timer (tests pass a fake).
    """

    def __init__(
        self,
        path: str | Path,
        *,
        flush_interval: float = 0.1,
        wall: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path = Path(path)
        try:
            self._fh: TextIO | None = self.path.open("w", newline="")
        except OSError as exc:
            raise InvalidInputError("log", f"cannot write {self.path}: {exc}") from exc
        self._w = csv.writer(self._fh, lineterminator="\n")
        self._wall = wall
        self.flush_interval = flush_interval
        self._w.writerow(COLUMNS)
        self._fh.flush()
        self._last_flush = wall()
        self.rows = 0
        self.flushes = 0

    def write(self, row: Sequence[object]) -> None:
        if self._fh is None:
            raise InvalidInputError("log", "the log is closed")
        if len(row) != len(COLUMNS):
            raise InvalidInputError("log", f"expected {len(COLUMNS)} fields, got {len(row)}")
        self._w.writerow([_fmt(v) for v in row])
        self.rows += 1
        now = self._wall()
        if now - self._last_flush >= self.flush_interval:
            self.flush(now)

    def flush(self, now: float | None = None) -> None:
        if self._fh is not None:
            self._fh.flush()
            self.flushes += 1
            self._last_flush = self._wall() if now is None else now

    def close(self) -> None:
        if self._fh is not None:
            self._fh.flush()
            self._fh.close()
            self._fh = None

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_run_log(path: str | Path) -> dict[str, list[str]]:
    """Columns of a run log as strings (a partial last line, from a kill, is skipped)."""
    with Path(path).open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(rows[0]) != COLUMNS:
        raise InvalidInputError("log", f"{path}: not a run log")
    data: dict[str, list[str]] = {c: [] for c in COLUMNS}
    body = rows[1:]
    for i, row in enumerate(body):
        if len(row) != len(COLUMNS):
            if i == len(body) - 1:
                break  # the partial last line a kill can leave
            raise InvalidInputError("log", f"{path} line {i + 2}: expected {len(COLUMNS)} fields")
        for c, v in zip(COLUMNS, row, strict=True):
            data[c].append(v)
    return data
