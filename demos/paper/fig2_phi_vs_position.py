"""Fig. 2: the rotation φ against the contact-line position, one panel per run, coloured by regime.

Usage: python demos/paper/fig2_phi_vs_position.py RUN_DIR ... --out DIR
"""

import sys

from _cli import main

if __name__ == "__main__":
    sys.exit(main("fig2", __doc__))
