"""Fig. 4: φ_min, φ_mean, φ_max against V̄ with the analytical curves; the CSV is the Speed table.

Usage: python demos/paper/fig4_phi_vs_speed.py RUN_DIR ... --out DIR
"""

import sys

from _cli import main

if __name__ == "__main__":
    sys.exit(main("fig4", __doc__))
