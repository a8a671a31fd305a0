"""`husp`: the command-line tool. Each area of the project registers its own subcommands.

A module listed in COMMAND_MODULES defines `register(subparsers)`, which adds its
subcommands with `subparsers.add_parser(...)` and sets `func` to a callable taking the
parsed arguments and returning an exit code.
"""

import argparse
import importlib
import sys

COMMAND_MODULES = [
    "husp.bench_cli",
    "husp.server.cli",
    "husp.sim.cli",
    "husp.cases.cli",
    "husp.probe.cli",
    "husp.phantom.cli",
    "husp.capture.cli",
    "husp.assess.cli",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="husp", description="HUSP: haptic ultrasound probe and training platform."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
