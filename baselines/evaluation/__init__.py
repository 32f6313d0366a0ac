"""vistrack.baselines.evaluation: statistics, scoring of a policy against opponents, the
stress test of the corner guarantee and the learned-policy report.

Modules: `stats` (Wilson and Student-t intervals, from scipy), `scoring` (`evaluate`, `Score`),
`stress` (the guarantee in the simulator), `learned_report` (stress test with learned evaders and
the learned cross-play, which runs as a tournament config).
"""
