"""Writing a run to disk: the run directory of docs/DESIGN.md."""
