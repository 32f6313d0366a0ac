"""The `vistrack` command line: `main` and one ``*_command`` module per subcommand."""

from vistrack.baselines.cli.main import main

__all__ = ["main"]
