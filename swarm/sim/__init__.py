"""The in-process runtime: a whole mission in one process on a virtual clock, seeded."""
