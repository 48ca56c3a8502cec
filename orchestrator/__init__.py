"""hetcov: coverage control of heterogeneous multi-agent teams, run as a real FMI co-simulation.

The map of the package is docs/DESIGN.md; the command line is `hetcov` (hetcov.cli)."""

__version__ = "0.1.0"
