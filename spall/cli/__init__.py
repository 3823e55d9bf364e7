"""The ``spall`` command.

One module per sub-command (``spall/cli/<name>.py``), each a thin wrapper over library code
exposing ``add_parser(subparsers)`` and ``run(args) -> int``. Modules are imported only when
their sub-command runs, so ``spall --help`` stays fast and a broken optional extra does not
break the other commands.

Exit codes (all commands): 0 the run completed (fault found or not); 1 a user error (bad file,
impossible input, unwritable output, out of memory) — one line on stderr, a traceback only with
``--debug``; 2 a usage error (bad flags; ``spall simulate`` also uses 2 for bad parameter values, as
its contract says); 130 interrupted (Ctrl-C; nothing half-written is left behind).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import warnings

from spall.cli._flags import to_flags
from spall_core import __version__
from spall_core.errors import SpallError, SpallWarning

__all__ = ["main"]

#: sub-command -> (module, one-line help)
COMMANDS = {
    "simulate": ("spall.cli.simulate", "simulate a faulty-bearing record with labels"),
    "diagnose": ("spall.cli.diagnose", "find the fault and size an outer-race spall in files"),
    "generate": ("spall.cli.generate", "generate a labelled benchmark dataset from a recipe"),
    "benchmark": ("spall.cli.benchmark", "score the diagnosis on a dataset or the real recordings"),
    "report": ("spall.cli.report", "write the comparison report against Cui et al. (2016)"),
}

EPILOG = """\
examples:
  spall simulate --width-mm 2 --snr-db 10 --out rig.csv
  spall diagnose rig.csv --bearing 6307 --rpm 1500
  spall generate datasets/smoke.toml --out datasets/smoke
  spall benchmark datasets/smoke
  spall report --quick

exit codes: 0 completed, 1 bad input (one line on stderr), 2 usage error
"""


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="spall",
        description="Size outer-race bearing spalls from vibration (Cui et al., JSV 364, 2016).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"spall {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            continue  # sub-command not built yet
        p = module.add_parser(sub, name=name, help=help_text)
        p.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``spall`` with ``argv`` (default ``sys.argv[1:]``) and return the exit code."""
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.WARNING,
        format="spall: %(message)s",
        stream=sys.stderr,
    )
    shown = warnings.showwarning
    warnings.showwarning = _one_line_warning
    try:
        return int(args._run(args) or 0)
    except SpallError as exc:
        if args.debug:
            raise
        print(f"spall {args.command}: error: {to_flags(str(exc))}", file=sys.stderr)
        return getattr(args, "user_error_exit", 1)
    except KeyboardInterrupt:
        print(f"spall {args.command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        if args.debug:
            raise
        print(f"spall {args.command}: error: out of memory; use shorter records or fewer workers",
              file=sys.stderr)
        return getattr(args, "user_error_exit", 1)
    except BrokenPipeError:  # `spall diagnose ... --json | head`: the reader left; stop quietly
        _silence_stdout()
        return 1
    finally:
        warnings.showwarning = shown


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    # one line per warning on stderr ("spall: warning: ..."), not Python's file:line + source line
    name = "warning" if issubclass(category, SpallWarning) else f"warning ({category.__name__})"
    logging.getLogger("spall").warning("%s: %s", name, message)


def _silence_stdout() -> None:
    # Python flushes stdout at exit; point it at /dev/null so that flush cannot fail again
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout without a file descriptor (tests)
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
