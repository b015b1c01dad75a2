"""Test configuration: the NumPy oracles of tests/oracles.py are importable as ``oracles``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
