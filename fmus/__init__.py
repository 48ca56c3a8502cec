"""The agent FMUs: C sources (one shared FMI 2.0 wrapper, one model.c per kind) and their builder."""
