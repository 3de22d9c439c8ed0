"""Scenarios: YAML files in ``config/scenarios/``, run by :mod:`pandahrc.scenarios.runner`."""
