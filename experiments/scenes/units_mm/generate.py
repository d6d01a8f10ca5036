#!/usr/bin/env python3
"""units_mm (validation): units. The small room of units_twin.py in millimetres.

Its twin units_m is the same scene with every coordinate x 1/1000; the
same Kd and Ke. A solver whose tolerances, minimum areas or ray offsets are absolute
lengths gives different radiances for the two.
"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(HERE))
import units_twin  # noqa: E402


def main():
    s = units_twin.build("mm")
    s.write(HERE)
    print(s.summary())


if __name__ == "__main__":
    main()
