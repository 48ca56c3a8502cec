"""Hosting an agent FMU, in-process or as its own process on the zenoh bus."""
