"""Benchmarks of brhl-gym: scripts that measure and save, not tests."""
