"""The ``pregme`` command: thin subcommands over library functions.

The face of the package, and the only place that knows argparse: each module of this package
registers a group of verbs (``register(subparsers)``) whose handlers check their flags and call
library functions; this file only assembles them. A subcommand's handler returns the exit code. Bad input exits
with code 2 and one line naming the parameter, its value and what is valid.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading

from pregme.errors import ConfigError

# Modules that contribute subcommands, each with ``register(subparsers)``.
_COMMAND_MODULES = (
    "pregme.cli.check_params",    # check-params
    "pregme.cli.run",             # run, list
    "pregme.cli.experiments",     # table, reproduce, tune
    "pregme.cli.compare_flight",  # compare-flight
    "pregme.cli.faults",          # faults
    "pregme.cli.replay",          # replay
    "pregme.cli.mismatch",        # mismatch
    "pregme.cli.vehicle",         # vehicle
    "pregme.cli.px4",             # px4-sim
    "pregme.cli.real_flights",    # calibrate, real-flights
)


class _OneLineErrors(argparse.ArgumentParser):
    """argparse with bad-flag errors on one line (``pregme run: error: ...``), exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineErrors(
        prog="pregme",
        description="PreGME control of aerial manipulators, and its MuJoCo benchmark (see the README).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except ConfigError as err:
        print(f"pregme {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        return interrupted(args.command, err)


def interrupted(command: str, err: KeyboardInterrupt) -> int:
    """One line and the exit status 128 + the signal (130 for SIGINT, 143 for SIGTERM:
    :class:`pregme.experiments.sweep.Interrupted`); a trial still running in a thread (``--backend
    threads``) cannot be stopped and must not keep the process alive, so then the process ends here."""
    signum = getattr(err, "signum", signal.SIGINT)
    print(f"pregme {command}: interrupted ({signal.Signals(signum).name}); finished trials are stored, rerun "
          "the same command to resume", file=sys.stderr)
    if threading.active_count() > 1:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(128 + signum)
    return 128 + signum


if __name__ == "__main__":
    sys.exit(main())
