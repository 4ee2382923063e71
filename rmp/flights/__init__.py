"""Flights of a typed config: an Experiment built once (maze, field X, references, controller,
gains, start) and flown (experiment), and the user's field functions, judged before they are
imported (user)."""
