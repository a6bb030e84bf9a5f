"""The maintainers' fitting and regeneration scripts: ``brake fit NAME`` (``python -m train.fit.NAME``),
each with ``--check`` to recompute what the kit ships and compare."""
