#!/usr/bin/env python3
"""units_m (validation): units. The small room of units_twin.py, in metres; its twin
units_mm has every coordinate x 1000 (units_twin.py says why the pair)."""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import units_twin  # noqa: E402

if __name__ == "__main__":
    units_twin.main("m", __file__)
