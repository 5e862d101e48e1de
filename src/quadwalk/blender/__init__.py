"""The Blender add-on: the .zip that installs it (``quadwalk blender-addon``).

The add-on itself is :mod:`quadwalk.blender.addon` (it imports ``bpy`` and runs
only inside Blender); this module, importable anywhere, writes the zip::

    quadwalk_blender/__init__.py           the add-on (quadwalk/blender/addon.py)
    quadwalk_blender/blender_manifest.toml the extension manifest (Blender 4.2+)
    quadwalk_blender/vendor/quadwalk/...   this quadwalk, its Python sources and examples
    quadwalk_blender/wheels/*.whl          wheels given with ``wheels=`` (optional)

It installs both ways Blender 4.2 and later offer: as an extension
(``Get Extensions > Install from Disk``, or
``bpy.ops.extensions.package_install_files``), which reads the manifest and
installs its wheels, and as a legacy add-on (``Preferences > Add-ons >
Install``, ``bpy.ops.preferences.addon_install``), which reads ``bl_info``.

How quadwalk reaches Blender's Python: the add-on puts its ``vendor`` folder
first on ``sys.path``, so the quadwalk that bakes is the one that wrote the
zip. Blender bundles numpy; quadwalk also needs scipy and pygltflib, which
Blender does not ship. Pass their wheels for Blender's Python and platform
(``pip download scipy pygltflib --only-binary=:all: --python-version 3.11
--platform manylinux_2_28_x86_64 -d wheels``) and the manifest lists them, so
installing the extension installs them; without them the add-on reports, on
the first bake, which module is missing and how to add it.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Iterable
from pathlib import Path

from quadwalk import __version__
from quadwalk.errors import InputError
from quadwalk.util import atomic_write

#: The add-on's package name inside Blender (and the extension's id).
ADDON_PACKAGE = "quadwalk_blender"

#: Oldest Blender the add-on supports: the first with extensions.
BLENDER_MIN = (4, 2, 0)

#: Files of the quadwalk package bundled into the add-on (relative globs).
_BUNDLED = ("**/*.py", "examples/*.json")


def _package_dir() -> Path:
    return Path(__file__).resolve().parents[1]


def manifest(wheels: Iterable[str] = ()) -> str:
    """The extension's ``blender_manifest.toml`` text, listing ``wheels`` (zip paths)."""
    lines = [
        'schema_version = "1.0.0"',
        f'id = "{ADDON_PACKAGE}"',
        f'version = "{__version__}"',
        'name = "quadwalk"',
        'tagline = "Walk a rigged quadruped along a path of circles and tangents"',
        'maintainer = "quadwalk"',
        'type = "add-on"',
        f'blender_version_min = "{".".join(map(str, BLENDER_MIN))}"',
        'license = ["SPDX:MIT"]',
        'tags = ["Animation", "Rigging"]',
        "",
        "[permissions]",
        'files = "Read the path graph file to walk"',
    ]
    wheels = list(wheels)
    if wheels:
        listed = ", ".join(f'"./{w}"' for w in wheels)
        lines.insert(-3, f"wheels = [{listed}]")
    return "\n".join(lines) + "\n"


def bundled_sources() -> list[tuple[str, Path]]:
    """(path inside the zip, file) of every quadwalk source the add-on carries.

    The Python modules and the bundled example graphs; not caches, not the
    editor's static web files (the add-on has no use for them).
    """
    root = _package_dir()
    files = sorted({f for pattern in _BUNDLED for f in root.glob(pattern)})
    out = []
    for f in files:
        rel = f.relative_to(root)
        if "__pycache__" in rel.parts or rel.parts[:2] == ("edit", "static"):
            continue
        out.append((f"{ADDON_PACKAGE}/vendor/quadwalk/{rel.as_posix()}", f))
    return out


def write_addon(out: str | os.PathLike[str], wheels: Iterable[str | os.PathLike[str]] = ()) -> Path:
    """Write the add-on zip to ``out`` (atomically) and return its path.

    Parameters
    ----------
    out : path
        The .zip to write.
    wheels : paths, optional
        ``.whl`` files to bundle and list in the manifest (scipy and pygltflib
        for Blender's Python, see the module docstring).
    """
    out = Path(out)
    if out.suffix.lower() != ".zip":
        raise InputError(f"{out}: the add-on is written as a .zip, got {out.suffix or 'none'!r}")
    wheel_files = [Path(w) for w in wheels]
    for w in wheel_files:
        if w.suffix != ".whl" or not w.is_file():
            raise InputError(f"--wheel {w}: not a .whl file")
    addon = Path(__file__).with_name("addon.py")
    inside = [f"wheels/{w.name}" for w in wheel_files]
    with atomic_write(out) as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(addon, f"{ADDON_PACKAGE}/__init__.py")
        z.writestr(f"{ADDON_PACKAGE}/blender_manifest.toml", manifest(inside))
        for name, file in bundled_sources():
            z.write(file, name)
        for name, w in zip(inside, wheel_files, strict=True):
            z.write(w, f"{ADDON_PACKAGE}/{name}")
    return out
