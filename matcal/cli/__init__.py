"""The ``matcal`` command: one entry point, one module per command group.

Each ``matcal/cli/<group>.py`` exposes ``register(subparsers)`` which adds its
sub-commands and sets ``func`` (a callable ``func(args) -> int``) on them.
This package is the only place that talks to the terminal; library code logs.

Errors: a :class:`matcal.errors.MatcalError` becomes one line on stderr
(``matcal: error: ...``) and a non-zero exit; ``--debug`` shows tracebacks.

Output paths are checked before any command runs (:func:`check_outputs`):
``--out`` is a directory unless the command sets ``out_kind`` (``"file"``,
or ``"media"``: a file with a suffix, a frames directory without one),
``--json`` is a file.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import sys
from pathlib import Path

from .. import __version__
from ..errors import MatcalError

__all__ = ["main", "build_parser", "check_outputs", "join_dash_values"]

#: command-group modules, in help order; a missing one is skipped.
GROUPS = ("simulate", "synth", "fit_modulus", "fit_damping", "plan", "report", "fsi", "sweep", "demo")


class _Parser(argparse.ArgumentParser):
    """argparse that exits with one clear line (no usage dump) on bad args."""

    def error(self, message):  # noqa: D401
        sys.stderr.write(f"matcal: error: {message} (see '{self.prog} --help')\n")
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="matcal", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"matcal {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in GROUPS:
        try:
            mod = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{name}":
                continue
            raise
        mod.register(sub)
    return p


#: Options whose value may start with "-" followed by a digit ("--band -5:100"): argparse
#: would take such a value for an option; it is joined ("--band=-5:100") so the option's
#: own check can name what is wrong with it.
DASH_VALUE_OPTIONS = ("--band",)


def join_dash_values(argv: list[str]) -> list[str]:
    """``[..., "--band", "-5:100", ...]`` -> ``[..., "--band=-5:100", ...]`` (see above)."""
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if tok in DASH_VALUE_OPTIONS and len(nxt) > 1 and nxt[0] == "-" and (nxt[1].isdigit()
                                                                              or nxt[1] == "."):
            out.append(f"{tok}={nxt}")
            i += 2
        else:
            out.append(tok)
            i += 1
    return out


def check_outputs(args) -> None:
    """Fail (InputError, one line) on an ``--out`` / ``--json`` that cannot be written, before work."""
    from ..atomic import check_output_path

    if getattr(args, "out", None):
        kind = getattr(args, "out_kind", "dir")
        if kind == "media":
            kind = "file" if Path(args.out).suffix else "dir"
        check_output_path(args.out, kind, "--out")
    if getattr(args, "json", None):
        check_output_path(args.json, "file", "--json")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(join_dash_values(sys.argv[1:] if argv is None else list(argv)))
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    args.argv = list(sys.argv if argv is None else ["matcal", *argv])
    try:
        check_outputs(args)
        return int(args.func(args) or 0)
    except MatcalError as exc:
        if args.debug:
            raise
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        sys.stderr.write(f"matcal: error: {msg}\n")
        return exc.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("matcal: interrupted\n")
        return 130
    except Exception as exc:  # a bug: still one line unless --debug
        if args.debug:
            raise
        sys.stderr.write(f"matcal: internal error: {type(exc).__name__}: {exc} "
                         "(re-run with --debug for a traceback)\n")
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
