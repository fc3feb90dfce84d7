"""Run every benchmark in this folder and print the figures the issues name.

Usage: ``python benchmarks/run.py [--quick] [--json] [--only NAME]``

Each ``bench_*.py`` module here defines ``run(quick: bool) -> dict`` returning
figures keyed as the issues name them (units in the key). With ``--json`` the
last line of stdout is one JSON object holding all of them. Progress goes to
stderr. A benchmark that cannot run (a missing optional dependency) reports
``null`` for its figures and says why on stderr.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import platform
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load(path: Path):  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(path.stem, path)
    if spec is None or spec.loader is None:
        raise ImportError(path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: fewer repetitions")
    ap.add_argument("--json", action="store_true", help="last stdout line is one JSON object")
    ap.add_argument("--only", default=None, help="run only bench_<ONLY>.py")
    args = ap.parse_args(argv)

    figures: dict[str, object] = {}
    failed: list[str] = []
    for path in sorted(HERE.glob("bench_*.py")):
        name = path.stem.removeprefix("bench_")
        if args.only and name != args.only:
            continue
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        try:
            result = _load(path).run(quick=args.quick)
        except Exception:  # noqa: BLE001 - report and go on with the others
            traceback.print_exc()
            failed.append(name)
            continue
        figures.update(result)
        print(f"[bench] {name} done in {time.perf_counter() - t0:.1f} s", file=sys.stderr)

    figures["machine"] = f"{platform.machine()} {platform.python_version()}"
    figures["quick"] = args.quick
    width = max((len(k) for k in figures), default=10)
    for key, value in figures.items():
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"{key:<{width}}  {shown}")
    if args.json:
        clean = {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in figures.items()
        }
        print(json.dumps(clean))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
