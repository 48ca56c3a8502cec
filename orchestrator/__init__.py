"""hetcov orchestrator: the co-simulation master of heterogeneous coverage control."""

__version__ = "0.1.0"
