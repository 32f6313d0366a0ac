"""vistrack.policies: the Policy protocol, the corner solver, pursuit fields, scripted policies, play()."""
