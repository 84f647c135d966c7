#!/bin/sh
# Build steps shared by docker/Dockerfile, docker/apptainer.def and docker/check-recipe.sh.
#   provision.sh system PACKAGE_LIST   apt-get the Debian packages listed (comments stripped)
#   provision.sh project SOURCE_DIR    pip-install soft_wetting, no dependencies (Debian's dolfinx)
#   provision.sh report                print the versions of the installed stack
set -eu

# The build mirror's sid index may be past its Valid-Until date; harmless on a fresh mirror.
APT_OPTS="-o Acquire::Check-Valid-Until=false -o Acquire::Retries=3"
APT_OPTS="$APT_OPTS -o APT::Install-Recommends=false"

packages() {
    sed -e 's/#.*//' "$1" | tr -s ' \t\r\n' ' '
}

case "${1:-}" in
system)
    list="${2:?package list file}"
    export DEBIAN_FRONTEND=noninteractive
    # shellcheck disable=SC2086  # word splitting of the option and package lists is intended
    apt-get $APT_OPTS update
    # shellcheck disable=SC2046,SC2086
    apt-get $APT_OPTS install -y $(packages "$list")
    apt-get clean
    rm -rf /var/lib/apt/lists/*
    ;;
project)
    src="${2:?source directory}"
    # --no-deps: dolfinx, mpi4py, gmsh ... come from Debian, not from the PyPI pins in pyproject.
    # --no-build-isolation: build with Debian's setuptools, no network access to PyPI needed.
    python3 -m pip install --no-deps --no-build-isolation --break-system-packages \
        --no-cache-dir --force-reinstall --root-user-action=ignore "$src"
    ;;
report)
    dpkg-query -W -f='${Package} ${Version}\n' python3-dolfinx-real python3-petsc4py-real \
        python3-mpi4py openmpi-bin python3 2>/dev/null || true
    python3 - <<'PY'
import dolfinx
import soft_wetting
from mpi4py import MPI
from petsc4py import PETSc

petsc = ".".join(str(v) for v in PETSc.Sys.getVersion())
packages = [p for p in ("mumps", "superlu_dist", "hypre") if PETSc.Sys.hasExternalPackage(p)]
print(f"soft_wetting {getattr(soft_wetting, '__version__', '?')}, dolfinx {dolfinx.__version__}, "
      f"PETSc {petsc} ({', '.join(packages)}), {MPI.Get_library_version().splitlines()[0]}")
PY
    ;;
*)
    echo "usage: provision.sh {system PACKAGE_LIST | project SOURCE_DIR | report}" >&2
    exit 2
    ;;
esac
