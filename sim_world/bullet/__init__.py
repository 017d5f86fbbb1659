"""The pybullet world: Turtlebot2 / Kobuki bodies, wheels, bumpers, targets (:mod:`.world`)."""
