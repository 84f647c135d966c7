"""Fig. 1b: ridge profiles H(ξ) of each run (last profile) against the plane-strain model.

Usage: python demos/paper/fig1b_ridge_profiles.py RUN_DIR ... --out DIR
"""

import sys

from _cli import main

if __name__ == "__main__":
    sys.exit(main("fig1b", __doc__))
