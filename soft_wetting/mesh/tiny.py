"""The tiny meshes stored in ``meshes/`` for tests (a few hundred cells each).

Regenerate them with ``python -m soft_wetting.mesh.tiny meshes/`` (serial). The parameters are
here, in ℓ, so that tests can rebuild a mesh and compare it with the stored file.
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Callable
from pathlib import Path

from mpi4py import MPI

from soft_wetting.mesh.builders import box, solid_layer, tube
from soft_wetting.mesh.result import MeshResult
from soft_wetting.mesh.sizing import MeshSizes
from soft_wetting.reporting import LOG

TINY_SIZES = MeshSizes(contact_line=0.25, interface=0.5, wall=0.5, bulk=1.0, refine_radius=1.0)
"""Sizes of the tiny tube and layer: R = 5, h_s = 2, L = 10, z_m = 4 (in ℓ)."""

TUBE_GEOMETRY = dict(radius=5.0, wall_thickness=2.0, length=10.0, meniscus_z=4.0)
LAYER_GEOMETRY = dict(thickness=2.0, length=10.0, load_position=4.0)
BOX_GEOMETRY = dict(width=4.0, height=4.0, size=0.5)

TINY: dict[str, Callable[[MPI.Comm], MeshResult]] = {
    "tube_axisymmetric": lambda comm: tube(**TUBE_GEOMETRY, sizes=TINY_SIZES,
                                           kind="axisymmetric", comm=comm),
    "tube_planar": lambda comm: tube(**TUBE_GEOMETRY, sizes=TINY_SIZES, kind="planar",
                                     comm=comm),
    "solid_layer_planar": lambda comm: solid_layer(**LAYER_GEOMETRY, sizes=TINY_SIZES,
                                                   kind="planar", comm=comm),
    "box_planar": lambda comm: box(**BOX_GEOMETRY, kind="planar", comm=comm),
}
"""File stem → builder of the stored mesh ``meshes/<stem>.msh``."""


def write_tiny_meshes(out_dir: Path, comm: MPI.Comm = MPI.COMM_SELF) -> list[Path]:
    """Build every tiny mesh and write its gmsh file ``<stem>.msh`` into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, build in TINY.items():
        result = build(comm)
        (msh,) = result.msh.values()
        path = out_dir / f"{stem}.msh"
        path.write_bytes(msh)
        written.append(path)
        LOG.info("%s: %d cells", path, result.main.report()["cells"])
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path, help="folder for the .msh files (meshes/)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    write_tiny_meshes(args.out_dir)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
