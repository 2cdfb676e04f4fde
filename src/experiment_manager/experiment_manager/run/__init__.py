"""One run: its node plan, its nodes over DDS (composed or one process per node), its outcome,
logs, secret and ROS domain."""
