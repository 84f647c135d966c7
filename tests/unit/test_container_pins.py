"""The container recipes and pyproject pin the same dolfinx; both recipes install the same packages.

docker/check-recipe.sh (the real build in a Debian sid chroot) is too heavy for CI; these fast
checks catch the drift it would find: a Debian dolfinx pin whose upstream version differs from
pyproject's `dolfinx-solver-real==...`, or a Dockerfile and apptainer.def that install different
package lists. No dolfinx needed.
"""

from __future__ import annotations

import re
import subprocess
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCKER = REPO / "docker"
DEBIAN_DOLFINX = "python3-dolfinx-real"
PYPI_DOLFINX = "dolfinx-solver-real"


def debian_upstream_version(debian_version: str) -> str:
    """Upstream part of a Debian version (or apt glob): `1:0.11.0.post0-7` -> `0.11.0.post0`."""
    version = debian_version.rstrip("*")
    version = version.split(":", 1)[1] if ":" in version else version  # epoch
    if "-" in version:
        version = version.rsplit("-", 1)[0]  # Debian revision
    return re.sub(r"[+~](dfsg|ds|repack)\d*$", "", version)


def parse_release(version: str) -> tuple[tuple[int, ...], int | None]:
    """`0.11.0.post0` -> ((0, 11, 0), 0); `0.11.0` -> ((0, 11, 0), None)."""
    match = re.fullmatch(r"(\d+(?:\.\d+)*)(?:\.post(\d+))?", version)
    if match is None:
        raise ValueError(f"not a release version: {version!r}")
    post = None if match.group(2) is None else int(match.group(2))
    return tuple(int(p) for p in match.group(1).split(".")), post


def same_upstream(debian_version: str, pypi_version: str) -> bool:
    """True when a Debian package version and a PyPI version are the same upstream release."""
    return parse_release(debian_upstream_version(debian_version)) == parse_release(pypi_version)


def package_list(text: str) -> list[str]:
    """Package specs of a docker/debian-packages.txt text (comments and blank lines dropped)."""
    return [w for line in text.splitlines() for w in line.split("#", 1)[0].split()]


def pinned_version(specs: list[str], package: str) -> str:
    """The `=VERSION` of `package` in apt specs; fails if it is absent or unpinned."""
    for spec in specs:
        name, _, version = spec.partition("=")
        if name == package:
            if not version:
                raise ValueError(f"{package} is not pinned")
            return version
    raise ValueError(f"{package} is not in the package list")


def pyproject_pin(pyproject_text: str, package: str) -> str:
    """The `==VERSION` of `package` in any dependency list of a pyproject.toml text."""
    project = tomllib.loads(pyproject_text)["project"]
    requirements = list(project.get("dependencies", []))
    for extra in project.get("optional-dependencies", {}).values():
        requirements += extra
    for requirement in requirements:
        match = re.fullmatch(rf"{re.escape(package)}\s*==\s*(\S+)", requirement.strip())
        if match:
            return match.group(1)
    raise ValueError(f"{package}==... not found in pyproject.toml")


def installed_packages(recipe_text: str, docker_dir: Path) -> set[str]:
    """What a recipe apt-installs: the lists it hands to provision.sh plus any inline apt-get."""
    packages: set[str] = set()
    recipe_text = re.sub(r"(?m)^\s*#.*$", "", recipe_text)
    for list_path in re.findall(r"provision\.sh\s+system\s+(\S+)", recipe_text):
        packages |= set(package_list((docker_dir / Path(list_path).name).read_text()))
    joined = re.sub(r"\\\n", " ", recipe_text)
    for line in re.findall(r"apt(?:-get)?\s[^\n&;|]*\binstall\b([^\n&;|]*)", joined):
        packages |= {w for w in line.split() if not w.startswith("-")}
    return packages


def test_debian_version_parsing():
    assert debian_upstream_version("1:0.11.0.post0-7") == "0.11.0.post0"
    assert debian_upstream_version("1:0.11.0.post0-*") == "0.11.0.post0"
    assert debian_upstream_version("3.25.5+dfsg1-2") == "3.25.5"
    assert debian_upstream_version("0.9.0-3+b1") == "0.9.0"


def test_comparison_rejects_a_different_upstream():
    assert same_upstream("1:0.11.0.post0-7", "0.11.0.post0")
    assert not same_upstream("1:0.9.0-3", "0.11.0.post0")  # trixie's dolfinx
    assert not same_upstream("1:0.11.0-1", "0.11.0.post0")  # a different post release
    assert not same_upstream("1:0.11.1-1", "0.11.0")
    with pytest.raises(ValueError):
        same_upstream("1:0.11.0.post0-7", "0.11.0rc1")


def test_pin_lookup_fails_without_a_pin():
    with pytest.raises(ValueError, match="not pinned"):
        pinned_version(package_list("python3-dolfinx-real # latest\nmake\n"), DEBIAN_DOLFINX)
    with pytest.raises(ValueError, match="not in the package list"):
        pinned_version(["make"], DEBIAN_DOLFINX)


def test_debian_and_pypi_dolfinx_pins_agree():
    debian = pinned_version(
        package_list((DOCKER / "debian-packages.txt").read_text()), DEBIAN_DOLFINX
    )
    pypi = pyproject_pin((REPO / "pyproject.toml").read_text(), PYPI_DOLFINX)
    assert same_upstream(debian, pypi), f"Debian {debian} vs PyPI {pypi}"
    assert parse_release(pypi)[0][:2] == (0, 11), "the code is written against dolfinx 0.11"


def test_dockerfile_and_apptainer_install_the_same_packages():
    docker = installed_packages((DOCKER / "Dockerfile").read_text(), DOCKER)
    apptainer = installed_packages((DOCKER / "apptainer.def").read_text(), DOCKER)
    assert DEBIAN_DOLFINX in {spec.partition("=")[0] for spec in docker}
    assert docker == apptainer


def test_an_extra_inline_apt_install_is_detected():
    recipe = (DOCKER / "apptainer.def").read_text()
    edited = recipe + "\n%post\n    apt-get install -y \\\n        python3-pyvista\n"
    assert installed_packages(edited, DOCKER) - installed_packages(recipe, DOCKER) == {
        "python3-pyvista"
    }


def apptainer_section(definition: str, name: str) -> str:
    """The body of one `%name` section of an apptainer definition file."""
    match = re.search(rf"(?ms)^%{name}\s*$(.*?)(?=^%|\Z)", definition)
    if match is None:
        raise ValueError(f"no %{name} section")
    return match.group(1)


def test_both_recipes_run_the_same_provision_steps():
    # Same build steps in the same order: system packages, the project, the version report.
    steps = re.compile(r"provision\.sh\s+(system|project|report)\b")
    docker = steps.findall((DOCKER / "Dockerfile").read_text())
    apptainer = steps.findall(apptainer_section((DOCKER / "apptainer.def").read_text(), "post"))
    assert docker == apptainer == ["system", "project", "report"]
    assert (DOCKER / "provision.sh").is_file()


def apptainer_sources(definition: str, root: str = "/opt/soft_wetting/src/") -> set[str]:
    """Repository paths that the %files section copies into the project folder `root`."""
    pairs = (line.split() for line in apptainer_section(definition, "files").splitlines())
    return {pair[0] for pair in pairs if len(pair) == 2 and pair[1] == root + pair[0]}


def project_entries(tracked_files: list[str]) -> set[str]:
    """What the project copy must hold: non-dot top-level entries, docker/ file by file."""
    entries = set()
    for path in tracked_files:
        parts = path.split("/")
        if parts[0].startswith("."):
            continue
        entries.add("/".join(parts[:2]) if parts[0] == "docker" else parts[0])
    return entries


def tracked_files() -> list[str]:
    """The repository's tracked files, or (in a container's copy, without .git) the files there."""
    try:
        listing = subprocess.run(
            ["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True
        ).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        listing = []
    if listing:
        return listing
    ignored = {"build", "results", "docker/rootfs"}
    return [
        p.relative_to(REPO).as_posix()
        for p in REPO.rglob("*")
        if p.is_file()
        and not any(p.relative_to(REPO).as_posix().startswith(i + "/") for i in ignored)
        and not p.relative_to(REPO).parts[0].endswith(".egg-info")
    ]


def test_apptainer_copies_the_whole_project():
    copied = apptainer_sources((DOCKER / "apptainer.def").read_text())
    assert copied == project_entries(tracked_files())


def test_a_missing_project_entry_is_detected():
    definition = (
        (DOCKER / "apptainer.def")
        .read_text()
        .replace("    demos /opt/soft_wetting/src/demos\n", "")
    )
    missing = project_entries(tracked_files()) - apptainer_sources(definition)
    assert missing == {"demos"}
