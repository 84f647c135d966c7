"""Fig. 3: phase portraits φ against v_cl/V̄ (log), transient faint, settled window bold.

Usage: python demos/paper/fig3_phase_portraits.py RUN_DIR ... --out DIR
"""

import sys

from _cli import main

if __name__ == "__main__":
    sys.exit(main("fig3", __doc__))
