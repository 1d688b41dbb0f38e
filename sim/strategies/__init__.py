"""Strategies: the contract (:mod:`~sim.strategies.base`), each strategy in its own module and
the registry of names (:mod:`~sim.strategies.registry`); docs/strategies.md."""
