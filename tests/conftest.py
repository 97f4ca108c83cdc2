"""Make the tests' shared helper modules (``geometry_checks``) importable under
``--import-mode=importlib``."""

import sys
from pathlib import Path

__all__: list = []

sys.path.insert(0, str(Path(__file__).resolve().parent))
