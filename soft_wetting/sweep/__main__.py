"""`python -m soft_wetting.sweep ...`: the sweep commands (used by the Slurm array script)."""

from soft_wetting.sweep.cli import main

raise SystemExit(main())
