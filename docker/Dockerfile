# soft_wetting on Debian's dolfinx 0.11 (Debian sid: python3-dolfinx-real, Python 3.14, PETSc 3.25
# with MUMPS, SuperLU_dist and hypre, OpenMPI).
#
# Build from the repository root (the context must be the repository, the recipe lives in docker/):
#   docker build -f docker/Dockerfile -t soft-wetting .
# Run the tests (the default command), a scene, or anything else:
#   docker run --rm soft-wetting
#   docker run --rm -v "$PWD/results:/work/results" soft-wetting mpirun -n 2 soft-wetting run SCENE
# The same steps run for real, without a Docker engine, in docker/check-recipe.sh.
FROM debian:sid

# All apt work is in provision.sh, reading the package list that apptainer.def and
# check-recipe.sh use too.
COPY docker/debian-packages.txt docker/provision.sh /opt/soft_wetting/docker/
RUN sh /opt/soft_wetting/docker/provision.sh system /opt/soft_wetting/docker/debian-packages.txt

# The project (docker/Dockerfile.dockerignore keeps .venv, results, .git out of the context).
COPY . /opt/soft_wetting/src
RUN sh /opt/soft_wetting/docker/provision.sh project /opt/soft_wetting/src \
    && sh /opt/soft_wetting/docker/provision.sh report

# A non-root user: OpenMPI's mpirun refuses to run as root without --allow-run-as-root.
# The JIT cache goes to /tmp so that `docker run --user $(id -u):$(id -g)` (to own the files
# written into a mounted results folder) works with any uid.
RUN (id sw >/dev/null 2>&1 || useradd --create-home --uid 1000 sw) \
    && mkdir -p /work/results && chown -R sw:sw /work /opt/soft_wetting/src
USER sw
WORKDIR /work
ENV XDG_CACHE_HOME=/tmp/cache \
    PYTHONDONTWRITEBYTECODE=1

# The tests run from the project folder, as `make test` does (some use repository-relative paths).
CMD ["sh", "-c", "cd /opt/soft_wetting/src && exec python3 -m pytest -q -p no:cacheprovider tests"]
