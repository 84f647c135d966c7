"""`python -m soft_wetting` is the `soft-wetting` command."""

from soft_wetting.cli import main

raise SystemExit(main())
