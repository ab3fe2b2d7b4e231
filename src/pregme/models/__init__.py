"""MJCF assets and parameter tables of the simulated vehicles (package data; see README.md)."""
