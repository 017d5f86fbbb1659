"""``repatt-fit-sound``: the sound model (eq 4, eq 5) fitted to logged intensities."""
