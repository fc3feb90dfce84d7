"""Helpers shared by the CLI modules: parsing numbers and lists, loading params, JSON out."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams, resolve_params
from hea_opt.validation import finite_scalar


def add_params_option(parser: argparse.ArgumentParser, p_max: bool = True) -> None:
    parser.add_argument(
        "--params",
        metavar="NAME|FILE",
        default=None,
        help="parameter preset name or TOML file (default: paper)",
    )
    if p_max:
        parser.add_argument(
            "--p-max", metavar="KPA", default=None, help="override the pressure ceiling [kPa]"
        )


def params_from_args(args: argparse.Namespace) -> tuple[JointParams, str]:
    """Resolve ``--params`` and apply ``--p-max`` if present."""
    params, label = resolve_params(getattr(args, "params", None))
    raw = getattr(args, "p_max", None)
    if raw is not None:
        pmax = number("p-max", raw)
        params = params.with_(p_max_kpa=pmax)
    return params, label


def number(field: str, raw: Any) -> float:
    """A finite float from a CLI string; the error names the option."""
    try:
        value = float(raw)
    except (TypeError, ValueError):
        raise InvalidInputError(field, f"expected a number, got {raw!r}") from None
    return finite_scalar(field, value)


def integer(field: str, raw: Any, lo: int, hi: int) -> int:
    """An integer in [lo, hi] from a CLI string ("5", not "5.5" or "five")."""
    try:
        v = int(str(raw).strip())
    except ValueError:
        raise InvalidInputError(field, f"expected an integer, got {raw!r}") from None
    if not lo <= v <= hi:
        raise InvalidInputError(field, f"must be an integer in [{lo}, {hi}], got {v}")
    return v


def positive(field: str, raw: Any) -> float:
    """A finite number > 0 from a CLI string."""
    x = number(field, raw)
    if x <= 0:
        raise InvalidInputError(field, f"must be > 0, got {raw!r}")
    return x


def number_list(field: str, raw: str) -> list[float]:
    """``"-90,-60,30"`` -> [-90.0, -60.0, 30.0]; each element finite."""
    parts = [s.strip() for s in str(raw).split(",")]
    if not parts or any(s == "" for s in parts):
        raise InvalidInputError(field, f"expected a comma-separated list of numbers, got {raw!r}")
    out = []
    for i, s in enumerate(parts):
        try:
            out.append(number(field, s))
        except InvalidInputError as exc:
            raise InvalidInputError(field, exc.detail, index=i) from None
    return out


def number_range(field: str, raw: str) -> list[float]:
    """``"START:STOP:STEP"`` (stop included when hit exactly) -> list of floats."""
    parts = str(raw).split(":")
    if len(parts) != 3:
        raise InvalidInputError(field, f"expected START:STOP:STEP, got {raw!r}")
    start, stop, step = (number(field, s) for s in parts)
    if step <= 0:
        raise InvalidInputError(field, f"STEP must be > 0, got {step}")
    if stop < start:
        raise InvalidInputError(field, f"STOP must be >= START, got {raw!r}")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 1_000_000:
        raise InvalidInputError(field, f"too many points ({n})")
    return [start + i * step for i in range(n)]


def print_json(obj: Any) -> None:
    """One JSON object on stdout; NaN and inf become null."""
    sys.stdout.write(json.dumps(_clean(obj), allow_nan=False) + "\n")


def _clean(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return _clean(obj.item())
    return obj
