"""Applications built on the library: the real-data suite, the demo, the run summary, batch runs over
fleets of logs, live MAVLink navigation.

Top layer below the CLI: they compose readers, navigation, evaluation and reports, and nothing in
the library imports them.
"""
