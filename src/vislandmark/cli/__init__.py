"""The ``vislandmark`` command line: one module per command, each with ``add_parser(sub)`` and
``run(args)``; :func:`main` parses, dispatches, and turns every bad input into one line on
stderr and exit status 2."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence

from .. import __version__
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    PROG,
    InputError,
    Parser,
    display_name,
    in_option_terms,
    print_error,
    print_warning,
)

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "InputError",
    "build_parser",
    "display_name",
    "main",
]

COMMANDS = (
    "demo",
    "recognize",
    "explain",
    "locate",
    "track",
    "survey",
    "targets",
    "inspect",
    "teach",
    "calibrate",
    "watch",
    "batch",
)
"""The commands, each the module ``cli/NAME.py``, in the order ``--help`` lists them."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (:data:`EXIT_OK`, :data:`EXIT_BAD_INPUT`,
    :data:`EXIT_INTERRUPTED`)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(next((word for word in argv if not word.startswith("-")), None))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if not hasattr(args, "run"):
        parser.print_help()
        return EXIT_OK
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return args.run(args)
    except BrokenPipeError:
        # the reader of our output went away (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (InputError, ValueError, TypeError, OSError, ImportError, SystemError) as exc:
        # ValueError covers the library's file errors (TargetFileError, ImageFileError),
        # OSError its SourceError and the files that cannot be opened or written
        if _from_interrupt(exc):
            return _interrupted()
        if isinstance(exc, SystemError):
            raise
        print_error(in_option_terms(exc, option_names(parser)))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return _interrupted()


def option_names(parser: argparse.ArgumentParser) -> dict[str, str]:
    """Each destination of the parser's options (its commands' included) and how the command
    line writes it: ``{"box": "--box", "images": "IMAGE"}``, for the library's messages that
    name their parameter."""
    names: dict[str, str] = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                names.update(option_names(child))
        elif action.option_strings:
            names.setdefault(action.dest, max(action.option_strings, key=len))
        elif action.dest not in (argparse.SUPPRESS, "help"):
            names.setdefault(action.dest, action.metavar or action.dest.upper())
    return names


def _interrupted() -> int:
    sys.stderr.write(f"{PROG}: interrupted\n")
    return EXIT_INTERRUPTED


def _from_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` was raised while a KeyboardInterrupt was being handled: a Ctrl-C inside
    a compiled kernel surfaces as ``SystemError: CPUDispatcher(...) returned a result with an
    exception set``, or inside NumPy as another error."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library's warning (a bag read to where it was cut, say) as ``vislandmark: warning:
    MESSAGE``, one line on stderr."""
    print_warning(message)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of every command, or of ``command`` alone when it names one (so
    that a command imports only what it needs)."""
    parser = Parser(
        prog=PROG,
        description=(
            "Recognise guide marks (gray patterns, switch plates, outlets, labels) from the "
            "brightness ratios across their edges, and locate a vehicle from their bearings."
        ),
        epilog=(
            f"Exit status: {EXIT_OK} when every input was processed, {EXIT_BAD_INPUT} for bad "
            f"input (one line on stderr says what and where), {EXIT_INTERRUPTED} when stopped "
            "by Ctrl-C. VISLANDMARK_ENGINE=numpy or numba chooses who runs the sparse stages "
            "(default: the compiled kernels when Numba is installed, pip install "
            "'vislandmark[fast]')."
        ),
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=Parser)
    for name in (command,) if command in COMMANDS else COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser
