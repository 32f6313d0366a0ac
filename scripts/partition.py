"""Draw the corner-game figures: the same as `vistrack partition ...` (see --help)."""

from vistrack.baselines.cli.partition_command import main

if __name__ == "__main__":
    raise SystemExit(main())
