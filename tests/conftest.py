"""Test configuration: the NumPy oracles of tests/oracles.py are importable as ``oracles``, and the
development tools of ``tools/`` as ``tools``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
