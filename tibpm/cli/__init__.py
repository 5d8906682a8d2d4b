"""The command line, ``tibpm``: the only argparse layer."""

from tibpm.cli.main import main

__all__ = ["main"]
