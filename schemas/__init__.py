"""Contracts of the project: the demo dataset contract, artifact schemas, robot models, errors."""
