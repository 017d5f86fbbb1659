"""sim_world: worlds, target layouts, acoustics and engines for Rep-Att."""
