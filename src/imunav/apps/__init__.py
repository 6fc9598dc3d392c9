"""Applications built on the library: batch runs over fleets of logs, live MAVLink navigation."""
