#!/bin/bash
# Run docker/Dockerfile's steps for real, without a Docker engine, then the tests inside.
#
#   sudo docker/check-recipe.sh [PYTEST_ARGS...]
#
# A Debian sid root is made with debootstrap (reused when it already exists), and the Dockerfile's
# instructions are replayed in it with chroot: COPY copies from the repository (honouring
# docker/Dockerfile.dockerignore), RUN runs in the root, ENV/USER/WORKDIR are remembered for the
# checks. The Dockerfile itself is parsed, so the recipe and this check cannot drift apart.
# Then, as the image's user: import soft_wetting and dolfinx, a P2 Poisson solve serially and on
# 2 ranks (docker/smoke_poisson.py), an `mpirun --allow-run-as-root` solve as root, and pytest on
# PYTEST_ARGS (default: the Dockerfile's CMD targets, i.e. all tests) serially and on 2 ranks.
#
# Environment: SW_ROOTFS (default docker/rootfs/sid, git-ignored), SW_DEBIAN_MIRROR
# (default http://deb.debian.org/debian), SW_NP (ranks for the MPI checks, default 2),
# SW_SKIP_MPI_TESTS=1 / SW_SKIP_SERIAL_TESTS=1 (skip a pytest run), SW_COPY_FROM=git (`COPY .` takes the last
# commit, `git archive HEAD`, instead of the working tree: a consistent snapshot of a busy tree).
# Needs root (debootstrap, chroot, mount) and about 4 GB of disk. Exits non-zero on any failure.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dockerfile="$repo/docker/Dockerfile"
ignorefile="$repo/docker/Dockerfile.dockerignore"
rootfs="${SW_ROOTFS:-$repo/docker/rootfs/sid}"
mirror="${SW_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
np="${SW_NP:-2}"

say() { printf '\n== check-recipe: %s\n' "$*"; }
die() { printf '\ncheck-recipe: ERROR: %s\n' "$*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || die "needs root (debootstrap, chroot and mount); run it with sudo"
[ -f "$dockerfile" ] || die "no $dockerfile"

start_all=$SECONDS
declare -a timings=()
timed() {  # timed LABEL COMMAND...: run, record the wall time, fail loudly
    local label="$1" t0=$SECONDS
    shift
    say "$label"
    if "$@"; then
        timings+=("$(printf '%-46s %5ds  ok' "$label" $((SECONDS - t0)))")
    else
        timings+=("$(printf '%-46s %5ds  FAILED' "$label" $((SECONDS - t0)))")
        summary
        die "step failed: $label"
    fi
}
summary() {
    say "summary (rootfs $rootfs)"
    printf '%s\n' "${timings[@]}"
    printf '%-46s %5ds\n' "total" $((SECONDS - start_all))
}

# --- 1. the Debian sid root ---------------------------------------------------------------
if ! command -v debootstrap >/dev/null; then
    timed "host: apt-get install debootstrap" apt-get install -y debootstrap
fi
if [ ! -f "$rootfs/.sw-debootstrap-done" ]; then
    if [ -e "$rootfs" ] && [ -n "$(ls -A "$rootfs" 2>/dev/null)" ]; then
        die "$rootfs exists but is not a finished debootstrap; remove it (umount its proc first)"
    fi
    mkdir -p "$rootfs"
    timed "debootstrap --variant=minbase sid" debootstrap --variant=minbase sid "$rootfs" "$mirror"
    touch "$rootfs/.sw-debootstrap-done"
else
    say "reusing the sid root in $rootfs"
fi

# --- 2. mounts (/proc, /sys read-only, /dev/shm), undone on any exit --------------------
cleanup() {
    for m in "$rootfs/dev/shm" "$rootfs/sys" "$rootfs/proc"; do
        if mountpoint -q "$m"; then umount "$m" || umount -l "$m" || true; fi
    done
}
trap cleanup EXIT
mountpoint -q "$rootfs/proc" || mount -t proc proc "$rootfs/proc"
# sysfs read-only, as in a container: without it hwloc and UCX complain about missing topology.
mountpoint -q "$rootfs/sys" || mount -t sysfs -o ro sysfs "$rootfs/sys"
mkdir -p "$rootfs/dev/shm"
mountpoint -q "$rootfs/dev/shm" || mount -t tmpfs -o size=2g tmpfs "$rootfs/dev/shm"
cp -L /etc/resolv.conf "$rootfs/etc/resolv.conf" 2>/dev/null || true
# No daemons start inside the chroot during package installation.
printf '#!/bin/sh\nexit 101\n' >"$rootfs/usr/sbin/policy-rc.d"
chmod +x "$rootfs/usr/sbin/policy-rc.d"

# --- 3. replay the Dockerfile --------------------------------------------------------------
# Instructions with their continuation lines joined, comments dropped.
mapfile -t instructions < <(
    sed -e 's/^[[:space:]]*#.*$//' "$dockerfile" |
        awk '{ if (sub(/\\[[:space:]]*$/, "")) { line = line $0 " " }
               else { print line $0; line = "" } }' |
        sed -e 's/^[[:space:]]*//' -e '/^$/d'
)

declare -a env_vars=()
run_user=root
workdir=/
cmd_json=""

tar_excludes() {  # dockerignore patterns as tar --exclude options
    local p
    [ -f "$ignorefile" ] || return 0
    sed -e 's/#.*//' -e 's/^[[:space:]]*//' -e 's/[[:space:]]*$//' -e '/^$/d' "$ignorefile" |
        while read -r p; do
            case "$p" in  # `**/X`: X anywhere; otherwise relative to the context root
            \*\*/*) printf -- '--no-anchored\n--exclude=%s\n' "${p#\*\*/}" ;;
            *) printf -- '--anchored\n--exclude=./%s\n' "${p#/}" ;;
            esac
        done
}
mapfile -t excludes < <(tar_excludes)

copy_into_root() {  # copy_into_root SRC... DEST (Docker COPY semantics for files and dirs)
    local args=("$@") dest="${!#}" src target
    unset 'args[${#args[@]}-1]'
    for src in "${args[@]}"; do
        if [ "$src" = "." ]; then
            target="$rootfs$dest"
            rm -rf "$target"
            mkdir -p "$target"
            if [ "${SW_COPY_FROM:-tree}" = git ]; then  # the last commit, as a fresh clone has it
                git -C "$repo" archive --format=tar HEAD | tar -C "$target" -xf - || return 1
            else  # the working tree, as `docker build` sends it
                tar -C "$repo" --anchored --exclude=./docker/rootfs "${excludes[@]}" -cf - . |
                    tar -C "$target" -xf - || return 1
            fi
        else
            mkdir -p "$rootfs$dest"
            cp -a "$repo/$src" "$rootfs$dest" || return 1
        fi
    done
}

in_root() {  # in_root COMMAND: as root inside the chroot, with the Dockerfile's ENV so far
    chroot "$rootfs" /usr/bin/env -i \
        PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/root \
        DEBIAN_FRONTEND=noninteractive "${env_vars[@]}" /bin/sh -c "cd $workdir && $1"
}

for instruction in "${instructions[@]}"; do
    keyword="${instruction%% *}"
    rest="${instruction#* }"
    case "${keyword^^}" in
    FROM)
        [ "$rest" = "debian:sid" ] ||
            die "the Dockerfile is FROM '$rest'; this check only makes debian:sid"
        ;;
    COPY)
        # shellcheck disable=SC2086  # COPY's arguments are whitespace-separated paths
        timed "COPY $rest" copy_into_root $rest
        ;;
    RUN)
        timed "RUN ${rest:0:60}" in_root "$rest"
        ;;
    ENV)
        # KEY=VALUE pairs without spaces in the values (as in our Dockerfile)
        read -r -a pairs <<<"$rest"
        env_vars+=("${pairs[@]}")
        ;;
    USER) run_user="$rest" ;;
    WORKDIR) workdir="$rest" ;;
    CMD) cmd_json="$rest" ;;
    LABEL | ARG | EXPOSE | VOLUME | ENTRYPOINT) ;;
    *) die "unsupported Dockerfile instruction: $keyword" ;;
    esac
done
[ -n "$cmd_json" ] || die "the Dockerfile has no CMD"

# --- 4. checks inside, as the image's user -------------------------------------------------
user_home="$(chroot "$rootfs" getent passwd "$run_user" | cut -d: -f6)"
[ -n "$user_home" ] || die "user $run_user does not exist in the root"
as_user() {  # as_user COMMAND: like `docker run IMAGE COMMAND`
    chroot --userspec="$run_user:$run_user" "$rootfs" /usr/bin/env -i \
        PATH=/usr/local/bin:/usr/bin:/bin HOME="$user_home" USER="$run_user" "${env_vars[@]}" \
        /bin/sh -c "cd $workdir && $1"
}
src=/opt/soft_wetting/src
smoke="python3 $src/docker/smoke_poisson.py"

timed "versions (provision.sh report)" as_user "sh /opt/soft_wetting/docker/provision.sh report"
timed "import soft_wetting, dolfinx" \
    as_user "python3 -c 'import soft_wetting, dolfinx; print(dolfinx.__version__)'"
timed "poisson P2, serial" as_user "$smoke --ranks 1"
timed "poisson P2, mpirun -n $np" as_user "mpirun -n $np $smoke --ranks $np"
timed "poisson P2, mpirun --allow-run-as-root (root)" \
    in_root "mpirun --allow-run-as-root -n $np $smoke --ranks $np"

# pytest: the Dockerfile's CMD, or the same with the targets replaced by the arguments.
json_to_shell='import json, shlex, sys; print(shlex.join(json.loads(sys.argv[1])))'
cmd="$(chroot "$rootfs" python3 -c "$json_to_shell" "$cmd_json")"
if [ $# -gt 0 ]; then
    targets="$(printf '%q ' "$@")"
    cmd="cd $src && python3 -m pytest -x -q -p no:cacheprovider $targets"
else
    targets=tests
fi
if [ "${SW_SKIP_SERIAL_TESTS:-0}" != 1 ]; then
    timed "pytest, serial: ${cmd:0:50}" as_user "$cmd"
fi
if [ "${SW_SKIP_MPI_TESTS:-0}" != 1 ]; then
    timed "pytest, mpirun -n $np" as_user "cd $src && mpirun -n $np python3 -m mpi4py -m pytest \
-x -q -p no:cacheprovider -m 'not serial and not slow' $targets"
fi

summary
say "all checks passed"
