"""Elaboration: a spec document tree -> a flat, validated Model (the passes are in :mod:`.passes`)."""
