"""The coupled soft-wetting demo: a meniscus pushed through a soft Kelvin–Voigt tube.

    mpirun -n 2 .venv/bin/python demos/soft_wetting.py [--scene S] [--speed V] [--end T] [--out D]

It runs demos/meniscus_on_soft_tube.py, which holds the walk-through (default scene:
demos/scenes/demo.toml, a coarse, quick version of the paper's demos/scenes/soft_wetting.toml).

Why this file is more than one line: Python puts the script's directory first on sys.path, so
a file named soft_wetting.py in demos/ would be imported instead of the package by every demo
script here. Run as a script, it takes its directory off the path first; imported under the
package's name (by a sibling script), it takes itself out and hands over to the package.
"""

import importlib
import os
import runpy
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

if __name__ == "__main__":
    runpy.run_path(os.path.join(_HERE, "meniscus_on_soft_tube.py"), run_name="__main__")
else:  # `import soft_wetting` from a script in demos/: become the installed package
    del sys.modules[__name__]
    sys.modules[__name__] = importlib.import_module(__name__)
