"""Draw the corner-game figures: the same as `vistrack partition ...` (see --help)."""

from vistrack.baselines.commands.partition import main

if __name__ == "__main__":
    raise SystemExit(main())
