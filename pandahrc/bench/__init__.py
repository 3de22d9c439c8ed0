"""Benchmarks (``pandahrc bench ...``): print figures and write JSON. Not timed tests."""
