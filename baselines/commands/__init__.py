"""Subcommands of `vistrack` (one module each; see vistrack.baselines.cli.main)."""
