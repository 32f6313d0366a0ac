"""vistrack.baselines.reports: the documents a run leaves behind, composed from the layers below.

`tournament_report` (leaderboard.md/.csv, heatmaps and GIFs of a tournament run) and
`learned_report` (docs/learned_report.md: the stress test with learned evaders and the
learned-policy cross-play, played as a tournament). Drawing is in `vistrack.baselines.figures`.
"""
