"""vistrack.baselines.tournament: scripted evaluation tournaments, the project's main job.

`vistrack tournament [CONFIG] [--out DIR] [--workers N] [--episodes N]` plays every
pursuer x evader x map x N seeded episodes from shared start positions, streams one row
per episode to DIR/results.jsonl (resumable), and writes DIR/leaderboard.md/.csv, a
heatmap PNG per map and GIFs of the most interesting matchups.

Modules: `schema` (the TOML keys, pydantic), `tournament_config` (validated, hashed config), `store` (the results file),
`runner` (planning, shared starts and T* on corner maps), `workers` (tasks and the local
process pool), `ray_backend` (optional Ray), `leaderboard` (statistics per matchup,
rankings, Markdown/CSV). The outputs are written by `vistrack.baselines.reports.tournament_report`
with the drawings of `vistrack.baselines.figures.tournament_plots`. Submodules are imported on
use (nothing heavy at package import).
"""
