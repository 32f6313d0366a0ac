"""vistrack.baselines.figures: every matplotlib figure of the project (imported lazily).

Modules: `tournament_plots` (heatmaps, GIFs), `learned_plots` (the learned-policy report), and
the corner-game and pursuit-field figures. Nothing outside this package imports matplotlib, and
nothing in it is imported by the maths it draws.
"""
