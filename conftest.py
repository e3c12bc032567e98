"""Pytest root: the repo root is on sys.path so tests import world, agents and swarm."""
