"""Write the example rigs of the README: examples/cat.glb, examples/horse.glb and its map.

Run from the repository root: ``python tools/example_rigs.py``. The rigs are the
procedural test rigs of ``tests/rig_fixtures.py`` (skinned glTF 2.0 with pygltflib):
a cat with ``L_``/``R_`` names (its chains are found by name) and a horse whose
bones are called ``Bone``, ``Bone.001``, ... (found by shape, or mapped by hand
with ``examples/horse-map.json``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from rig_fixtures import build_rig, cat_bones, horse_bones  # noqa: E402


def bone(i: int) -> str:
    return f"Bone.{i:03d}" if i else "Bone"


def horse_map() -> dict[str, list[str]]:
    """The horse's chains by hand, in the order ``horse_bones`` lists its bones."""
    leg = lambda a, b: [bone(i) for i in range(a, b)]  # noqa: E731
    return {
        "spine": leg(0, 4),
        "neck": leg(4, 7),
        "tail": leg(7, 9),
        "LH": leg(9, 13),
        "LF": leg(13, 18),
        "RH": leg(18, 22),
        "RF": leg(22, 27),
    }


def main() -> None:
    ex = ROOT / "examples"
    build_rig(ex / "cat.glb", cat_bones())
    build_rig(ex / "horse.glb", horse_bones())
    (ex / "horse-map.json").write_text(json.dumps(horse_map(), indent=2) + "\n")
    for name in ("cat.glb", "horse.glb", "horse-map.json"):
        print(f"wrote examples/{name} ({(ex / name).stat().st_size:,} bytes)")


if __name__ == "__main__":
    main()
