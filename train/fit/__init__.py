"""The maintainers' fitting and regeneration scripts: ``brake fit NAME`` (``python -m train.fit.NAME``),
each with ``--check`` to recompute what the kit ships and compare."""

FIT_SEEDS = range(1000, 1012)
"""The healthy (and flagged) fit lives' seeds of the monitor's fits (sensors, prognostics,
sequential detector): disjoint from every evaluation seed."""
