"""Entry point of the ``hea-opt`` command.

Subcommands live in ``hea_opt/cli/cmd_*.py``; each module defines
``register(subparsers)`` and sets ``func`` on its parsers. ``func(args)``
returns the exit code.

Exit codes: 0 success, 2 bad input or usage (one line on stderr naming the
field, never a traceback), 3 infeasible (output still printed), 4 rig fault
or timeout, 1 anything unexpected (one line too).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys
from collections.abc import Sequence

from hea_opt.errors import HeaOptError, InvalidInputError, RigFault

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_INFEASIBLE = 3
EXIT_RIG = 4


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="hea-opt",
        description="Workspace, planning and control of a pneumatic antagonistic joint "
        "driven by two hyper-extension actuators (HEAs). Start with: hea-opt demo",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    import hea_opt.cli as pkg

    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("cmd_"):
            module = importlib.import_module(f"hea_opt.cli.{info.name}")
            module.register(sub)
    return parser


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Every option string (in any subparser) that takes exactly one value."""
    found: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                found |= _value_options(child)
        elif action.option_strings and action.nargs is None:
            found.update(action.option_strings)
    return found


def _join_negative_values(argv: list[str], value_opts: set[str]) -> list[str]:
    """``--angles -90:90:15`` -> ``--angles=-90:90:15`` so argparse does not take it for a flag."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if (
            tok in value_opts
            and i + 1 < len(argv)
            and argv[i + 1].startswith("-")
            and argv[i + 1] not in value_opts
            and len(argv[i + 1]) > 1
            and (argv[i + 1][1].isdigit() or argv[i + 1][1] in ".i" or argv[i + 1][1:4] == "nan")
        ):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns (and, as a console script, exits with) the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args_list = _join_negative_values(args_list, _value_options(parser))
    try:
        args = parser.parse_args(args_list)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    if args.verbose:
        logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    else:
        # the one long silent step a user would otherwise wonder about: compiling an MPC's
        # QP function the first time a configuration is used (30-60 s, then cached)
        progress = logging.getLogger("hea_opt.control.qp")
        if not progress.handlers:
            handler = logging.StreamHandler(sys.stderr)
            handler.setFormatter(logging.Formatter("hea-opt: %(message)s"))
            progress.addHandler(handler)
            progress.setLevel(logging.INFO)
    try:
        return int(args.func(args))
    except InvalidInputError as exc:
        sys.stderr.write(f"hea-opt {args.command}: error: {exc}\n")
        return EXIT_USAGE
    except RigFault as exc:
        sys.stderr.write(f"hea-opt {args.command}: rig fault: {exc}\n")
        return EXIT_RIG
    except HeaOptError as exc:
        sys.stderr.write(f"hea-opt {args.command}: error: {exc}\n")
        return EXIT_ERROR
    except KeyboardInterrupt:
        sys.stderr.write(f"hea-opt {args.command}: interrupted\n")
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # noqa: BLE001 - the CLI never shows a traceback
        sys.stderr.write(f"hea-opt {args.command}: internal error: {type(exc).__name__}: {exc}\n")
        return EXIT_ERROR


if __name__ == "__main__":
    raise SystemExit(main())
