"""Airframe files (``*.toml``) and the named sensor-noise presets built on them."""
