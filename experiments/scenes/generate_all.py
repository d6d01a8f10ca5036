#!/usr/bin/env python3
"""Regenerates every scene of the suite: runs each <scene>/generate.py (Python 3,
standard library only) and prints one summary line per scene. Generation is
deterministic, so a rerun rewrites identical files.

    python3 experiments/scenes/generate_all.py
"""
import glob
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

# the README's order: the tuning half, then the validation half
ORDER = ["gap_cabinet", "contact_stack", "louvre", "white_room", "multi_emitter", "clutter",
         "gap_slot", "thin_legs", "checker_tiles", "two_rooms", "rotated_ngons", "units_mm", "units_m",
         "mixed_room"]


def main():
    found = sorted(os.path.basename(os.path.dirname(p)) for p in glob.glob(os.path.join(HERE, "*", "generate.py")))
    scenes = [s for s in ORDER if s in found] + [s for s in found if s not in ORDER]
    failed = []
    for s in scenes:
        r = subprocess.run([sys.executable, os.path.join(HERE, s, "generate.py")], capture_output=True, text=True)
        sys.stdout.write(r.stdout)
        if r.returncode != 0:
            sys.stderr.write(r.stderr)
            failed.append(s)
    if failed:
        sys.exit("failed: " + ", ".join(failed))


if __name__ == "__main__":
    main()
