"""The ROS packages a robot model's file refers to (``package://NAME/...`` meshes), found
offline: a package the user did not register is looked for beside the model (the nearest
folder above the file whose ``package.xml`` names it), as ROS tools find one, and a package
found nowhere is refused with one line naming ``--robot-package`` — Drake's parser would
otherwise try to download ``drake_models`` from GitHub, which this project never does."""

from __future__ import annotations

import re
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

# Packages that Drake's default PackageMap fetches from the internet when first used.
REMOTE_PACKAGES = ("drake_models",)
_REFERENCE = re.compile(r"package://([A-Za-z0-9_\-]+)/")
_NAME = re.compile(r"<name>\s*([^<\s]+)\s*</name>")


def referenced_packages(model_file: Path) -> list[str]:
    """The package names that ``model_file`` (SDF/URDF/MJCF text) refers to, in order of
    first use."""
    try:
        text = Path(model_file).read_text(errors="replace")
    except OSError:
        return []
    return list(dict.fromkeys(_REFERENCE.findall(text)))


def package_folder_beside(model_file: Path, name: str) -> Path | None:
    """The nearest folder at or above ``model_file``'s folder whose ``package.xml`` declares
    package ``name``, or None."""
    for folder in Path(model_file).resolve().parents:
        manifest = folder / "package.xml"
        if manifest.is_file():
            found = _NAME.search(manifest.read_text(errors="replace"))
            if found and found.group(1) == name:
                return folder
    return None


def packages_for_model(model_file: Path, given: dict[str, str], known: set[str]) -> dict[str, str]:
    """``given`` (name → folder, from ``robot.packages`` / ``--robot-package``) completed with
    the packages that ``model_file`` refers to and that are neither given nor ``known`` (the
    project's own), each found beside the model. Raises ``LookupError`` with a one-line
    message naming ``--robot-package`` when one cannot be found."""
    packages = dict(given)
    for name in referenced_packages(model_file):
        if name in packages or name in known:
            continue
        folder = package_folder_beside(model_file, name)
        if folder is None:
            raise LookupError(
                f"robot model '{model_file}' uses package://{name}/ files, and no folder above it has a package.xml "
                f"naming '{name}': give the package's folder with --robot-package {name}=DIR (robot.packages: "
                f"{{{name}: DIR}} in a scenario); nothing is downloaded")
        packages[name] = str(folder)
    return packages


def forbid_downloads(package_map: PackageMap, given: dict[str, str]) -> None:
    """Remove Drake's remote packages that the user did not give a folder for, so that a
    model referring to one fails to parse instead of downloading it."""
    for name in REMOTE_PACKAGES:
        if name not in given and package_map.Contains(name):
            package_map.Remove(name)
