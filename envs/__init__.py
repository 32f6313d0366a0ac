"""vistrack.envs: the pursuit-evasion simulation (pymunk world, line of sight, PettingZoo env)."""
