"""Function-space helpers shared by the physics packages.

`collapse` exists because `FunctionSpace.collapse()` returns the collapsed-to-parent dof map as
a one-element list in dolfinx 0.11 and as an array in other releases; every caller wants one
int32 array to index the parent's dof array with.
"""

from __future__ import annotations

import numpy as np


def collapse(sub) -> tuple[object, np.ndarray]:
    """The collapsed copy of a mixed sub-space and, per collapsed dof, its dof in the parent."""
    space, parent_dofs = sub.collapse()
    if isinstance(parent_dofs, list):
        parent_dofs = parent_dofs[0]
    return space, np.asarray(parent_dofs, dtype=np.int32)
