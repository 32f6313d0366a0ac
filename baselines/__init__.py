"""vistrack.baselines: SB3 training, single-agent views, adapters, tournament, stress test and the CLI."""
