import argparse
import importlib
import subprocess
import sys

from husp.cli import COMMAND_MODULES


def test_every_subcommand_has_help():
    # the registration contract of husp/cli.py: each of COMMAND_MODULES adds its commands
    # to the subparsers it is given
    sub = argparse.ArgumentParser().add_subparsers(dest="command")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    assert sub.choices, "no subcommands registered"
    for name in sub.choices:
        out = subprocess.run(
            [sys.executable, "-m", "husp.cli", name, "--help"], capture_output=True, text=True
        )
        assert out.returncode == 0, (name, out.stderr)
        assert "usage:" in out.stdout
