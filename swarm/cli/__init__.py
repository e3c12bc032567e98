"""The `swarm` command: one subcommand per job, parsed here and handed to the packages below."""

from swarm.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
