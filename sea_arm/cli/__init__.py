"""``sea-arm``: list and run scenarios, run the benchmark, run the demo, design a spring.

One module per command (or command group), each owning its arguments (``add_parser``) and
its ``cmd_*``; :mod:`.common` holds what they share. Errors a user can fix (bad keys,
values, files) are printed as one line, ``error: ...``, with exit status 2 and no
traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading

from .. import scenarios
from ..errors import OutputError, SeaArmError
from . import (
    bench,
    campaign,
    compare,
    demo,
    design,
    hw,
    identify,
    keys,
    pfl,
    report,
    robot,
    run,
    safety_case,
    seaify,
    spring,
    validate,
)
from .common import _Parser, _terminate, _warning_lines

# in the order of `sea-arm --help`
COMMANDS = (
    keys,
    robot,
    run,
    report,
    compare,
    seaify,
    campaign,
    demo,
    validate,
    bench,
    spring,
    design,
    pfl,
    safety_case,
    identify,
    hw,
)
__all__ = ["COMMANDS", "build_parser", "main"]


class _Versions(argparse.Action):
    """``--version``: sea-arm's and its engines' versions, one per line."""

    def __call__(self, parser, namespace, values, option_string=None):
        from ..io.provenance import versions

        found = versions()
        print(f"sea-arm {found.pop('sea-arm') or 'unknown'}")
        for name, value in found.items():
            print(f"  {name} {value or 'not installed'}")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="sea-arm",
        description=__doc__.splitlines()[0],
        epilog="Results go to runs/ by default; `sea-arm keys SCENARIO` lists every key --set "
        "takes; each command's --help has the rest.",
    )
    parser.add_argument("--version", action=_Versions, nargs=0,
                        help="sea-arm's version and its dependencies'")  # fmt: skip
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    names = [s.name for s in scenarios.all_scenarios()]
    for command in COMMANDS:
        command.add_parser(sub, names)
    return parser


def main(argv: list[str] | None = None) -> int:
    from ..io import provenance

    provenance.COMMAND = ["sea-arm", *(sys.argv[1:] if argv is None else argv)]
    try:
        parser = build_parser()  # imports every scenario: part of the start-up
        args = parser.parse_args(argv)
    except SystemExit as done:  # --help, --version, or a usage error already printed
        return int(done.code or 0)
    except KeyboardInterrupt:  # a Ctrl-C while starting: quietly
        print("interrupted", file=sys.stderr)
        return 130
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    try:
        with _warning_lines():  # sea-arm's warnings as one line each, whatever the command
            return args.func(args)
    except OutputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 74
    except SeaArmError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `sea-arm keys | head`: the reader left, nothing to say
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as err:  # a bug, not the user's input: one line, the details in a file
        import tempfile
        import traceback

        with tempfile.NamedTemporaryFile(
            "w", prefix="sea-arm-internal-error-", suffix=".log", delete=False
        ) as log:
            log.write(f"sea-arm {' '.join(sys.argv[1:])}\n")
            traceback.print_exc(file=log)
        print(
            f"internal error: {type(err).__name__}: {err} (details in {log.name}; please "
            "report it with that file at the project's issue tracker)",
            file=sys.stderr,
        )
        return 70


if __name__ == "__main__":
    sys.exit(main())
