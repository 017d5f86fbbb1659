"""The wire of the ROS layer: names, codec, CDR, the in-process bus, lockstep barriers, input checks."""
