"""vistrack.baselines.tournament: scripted evaluation tournaments, the project's main job.

`vistrack tournament [CONFIG] [--out DIR] [--workers N] [--episodes N]` plays every
pursuer x evader x map x N seeded episodes from shared start positions, streams one row
per episode to DIR/results.jsonl (resumable), and writes DIR/leaderboard.md/.csv, a
heatmap PNG per map and GIFs of the most interesting matchups.

Modules: `config` (TOML -> validated, hashed config), `store` (the results file),
`runner` (planning, local workers, T* on corner maps), `ray_backend` (optional Ray),
`leaderboard` (rankings, Markdown/CSV), `report` (writes
all outputs), `maps` (the map names and builder of vistrack.envs). Submodules are
imported on use (nothing heavy at package import).
"""
