"""Hydra config groups of mosab, shipped as package resources (``pkg://mosab.conf``)."""
