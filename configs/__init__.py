"""The scenario files shipped with hetcov: thesis/ (one per thesis experiment) and examples/."""

from pathlib import Path

CONFIGS_DIR = Path(__file__).resolve().parent
