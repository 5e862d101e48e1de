"""Finding a rig's spine, neck/head, tail and four leg chains: by names, by shape, or by a map.

Names (case-insensitive, Rigify ``DEF-``/``ORG-`` and ``mixamorig:`` style
prefixes and ``.001`` numbering ignored): a bone's side comes from a
``.L``/``_l``/``-L``/``Left``/``L_`` style suffix or prefix, its leg from
keywords (fore: ``front``, ``fore``, ``arm``, ``hand``, ``shoulder``,
``scapula``, ``humerus``, ``radius``, ...; hind: ``hind``, ``back``, ``rear``,
``thigh``, ``shin``, ``femur``, ``tibia``, ``foot``, ``toe``, ``paw``, ...;
fore is tested first, so ``front_foot`` is a fore foot). A leg is the
deepest bone of its side and kind (digits, palms and face bones aside) and
its ancestors of the same side up to the first unsided bone.

Shape, when names find no leg: the four lowest leaf bones on separate
branches, each up to the nearest branching bone; the pair nearer the highest
non-leg bone (the head) is the fore pair; left is +y once the rig faces +x.

Then the spine is the bone path between the hind and fore legs' parents, the
neck runs from the fore legs' parent toward the most forward bone and the
tail from the spine's hind end to the most backward one, each stopping after
the first bone that branches (so face, jaw and ear bones ride rigidly on
the head). A map (:func:`load_rig_map`) names any of these by hand.
"""

from __future__ import annotations

import itertools
import json
import os
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.body.skeleton import LEGS
from quadwalk.errors import InputError
from quadwalk.rig.skeleton import Rig

LEG_NAMES = {"LF": "left fore", "RF": "right fore", "LH": "left hind", "RH": "right hind"}
_FORE = (
    "front", "fore", "arm", "hand", "shoulder", "scapula", "humerus", "radius", "ulna",
    "elbow", "carpus", "carpal", "wrist", "clavicle", "f_toe", "f_foot", "f_leg", "f_paw",
)  # fmt: skip
_HIND = (
    "hind", "back", "rear", "thigh", "shin", "femur", "tibia", "fibula", "knee", "stifle",
    "calf", "hock", "tars", "leg", "foot", "toe", "paw", "hoof", "heel", "ankle", "hip",
)  # fmt: skip
# Never part of a leg: long words anywhere in the name, short ones as whole words
# (``forearm`` has an "ear", ``forehead`` is caught by name).
_NOT_LEG = (
    "finger", "thumb", "index", "middle", "pinky", "digit", "breast", "pelvis", "twist",
    "target", "tweak", "temple", "tongue", "teeth", "mouth", "whisker", "cheek", "forehead",
)  # fmt: skip
_NOT_LEG_WORD = (
    "palm", "ring", "claw", "nail", "ear", "eye", "lid", "brow", "lip", "nose", "jaw", "chin",
    "face", "head", "horn", "mane", "wing", "pole", "ctrl", "ik", "mch", "vis",
)  # fmt: skip
_HEAD = ("head", "skull", "cranium")
_PREFIX = re.compile(r"^(?:.*[:|])?(?:(?:def|org|mch|drv)[-_.])?", re.I)
_NUMBER = re.compile(r"[._\-]?\d+$")
_SIDE_SUFFIX = re.compile(r"[._\- ](l|r|left|right)$")
_SIDE_PREFIX = re.compile(r"^(l|r|left|right)[._\- ]")
_SIDE_WORD = re.compile(r"(left|right)")
MAP_KEYS = ("LF", "RF", "LH", "RH", "spine", "neck", "tail", "forward")


@dataclass(frozen=True)
class Leg:
    """One leg chain.

    Attributes
    ----------
    name : str
        ``LF``, ``RF``, ``LH`` or ``RH``.
    bones : tuple of int
        Bone indices from the top (shoulder or hip) to the foot; the IK
        segments run from each bone's head to the next one's, the last bone
        (the foot or toe, and a flat sole before it) keeps its rest attitude,
        turned to its foothold's heading, and its head is the foot's contact
        point.
    """

    name: str
    bones: tuple[int, ...]

    @property
    def top(self) -> int:
        return self.bones[0]

    @property
    def foot(self) -> int:
        return self.bones[-1]


@dataclass(frozen=True)
class Chains:
    """A rig's chains (bone indices).

    Attributes
    ----------
    spine : tuple of int
        Hind legs' parent to fore legs' parent (pelvis to chest), in order.
    neck : tuple of int
        After the chest to the head, in order (may be empty).
    tail : tuple of int
        From the base of the tail to its tip (may be empty).
    legs : tuple of Leg
        LF, RF, LH, RH.
    trunk : tuple of int
        Ancestors of the spine's first bone, root first (they move with the body).
    """

    spine: tuple[int, ...]
    neck: tuple[int, ...]
    tail: tuple[int, ...]
    legs: tuple[Leg, Leg, Leg, Leg]
    trunk: tuple[int, ...] = ()

    def leg(self, name: str) -> Leg:
        return self.legs[LEGS.index(name)]

    def named(self, rig: Rig) -> dict[str, list[str]]:
        """The chains by bone name (the rig-map format)."""
        out: dict[str, list[str]] = {
            k: [rig.names[b] for b in getattr(self, k)] for k in ("spine", "neck", "tail")
        }
        for leg in self.legs:
            out[leg.name] = [rig.names[b] for b in leg.bones]
        return out


def split_name(name: str) -> tuple[str | None, str]:
    """(side ``"L"``/``"R"``/None, base name lower-case without side and numbering)."""
    s = _PREFIX.sub("", name).lower().strip()
    side = None
    for _ in range(4):
        t = _NUMBER.sub("", s)
        m = _SIDE_SUFFIX.search(t)
        if m and side is None:
            side = m.group(1)[0].upper()
            t = t[: m.start()]
        if t == s:
            break
        s = t
    if side is None:
        m = _SIDE_PREFIX.match(s)
        if m:
            side, s = m.group(1)[0].upper(), s[m.end() :]
    if side is None:
        m = _SIDE_WORD.search(s)
        if m:
            side = m.group(1)[0].upper()
            s = (s[: m.start()] + s[m.end() :]).strip("._- ")
    s = _NUMBER.sub("", s)
    return side, re.sub(r"[.\- ]", "_", s)


def not_leg(base: str) -> bool:
    """Whether a base name is never part of a leg (digits, face, helpers)."""
    words = re.split(r"[_\d]+", base)
    return any(k in base for k in _NOT_LEG) or any(w in _NOT_LEG_WORD for w in words)


def leg_kind(base: str) -> str | None:
    """``"F"``, ``"H"`` or None for a bone's base name."""
    if not_leg(base):
        return None
    # Rigify's f_/r_ (front, rear): an r_ that is not the side (``r_toe.L``).
    if base.startswith("f_"):
        return "F"
    if base.startswith(("r_", "h_")):
        return "H"
    if any(k in base for k in _FORE):
        return "F"
    if any(k in base for k in _HIND):
        return "H"
    return None


def _seen(rig: Rig, limit: int = 40) -> str:
    names = list(rig.names)
    more = f" ... ({len(names) - limit} more)" if len(names) > limit else ""
    return ", ".join(names[:limit]) + more


def _missing(rig: Rig, leg: str) -> InputError:
    return InputError(
        f"{rig.source}: cannot find the {LEG_NAMES[leg]} leg ({leg}); bones seen: {_seen(rig)}"
    )


def legs_by_name(rig: Rig) -> dict[str, tuple[int, ...]]:
    """Leg chains found from bone names (any that are found)."""
    info = [split_name(n) for n in rig.names]
    deform = [n.lower().startswith("def-") for n in rig.names]
    only_def = any(deform)
    kinds = [leg_kind(base) if side else None for side, base in info]
    out: dict[str, tuple[int, ...]] = {}
    depth = rig.depth
    for leg in LEGS:
        side, kind = leg[0], leg[1]
        cand = [
            b
            for b in range(len(rig))
            if info[b][0] == side and kinds[b] == kind and (deform[b] or not only_def)
        ]
        if not cand:
            continue
        end = max(cand, key=lambda b: (depth[b], -b))
        chain = [end]
        p = int(rig.parents[end])
        while p >= 0 and info[p][0] == side and (deform[p] or not only_def):
            k = kinds[p]
            base = info[p][1]
            if k is None and not_leg(base):
                break
            if k not in (kind, None):
                break
            chain.append(p)
            p = int(rig.parents[p])
        out[leg] = tuple(reversed(chain))
    return out


def _leaf_chains(rig: Rig) -> list[tuple[int, ...]]:
    """The four lowest leaf bones' chains up to the nearest branching bone."""
    pos = rig.rest_positions
    kids = rig.children
    leaves = [b for b in range(len(rig)) if not kids[b] and rig.parents[b] >= 0]
    leaves.sort(key=lambda b: pos[b, 2])
    chains: list[tuple[int, ...]] = []
    used: set[int] = set()
    for leaf in leaves:
        chain = [leaf]
        p = int(rig.parents[leaf])
        while p >= 0 and len(kids[p]) == 1 and rig.parents[p] >= 0:
            chain.append(p)
            p = int(rig.parents[p])
        if used.intersection(chain):
            continue
        used.update(chain)
        chains.append(tuple(reversed(chain)))
        if len(chains) == 4:
            break
    return chains


def legs_by_shape(rig: Rig) -> dict[str, tuple[int, ...]]:
    """Leg chains from the skeleton's shape, for a rig already facing +x."""
    chains = _leaf_chains(rig)
    if len(chains) < 4:
        return {}
    pos = rig.rest_positions
    tops = np.array([pos[c[0]] for c in chains])
    order = np.argsort(-tops[:, 0])
    fore, hind = order[:2], order[2:]
    out = {}
    for pair, kind in ((fore, "F"), (hind, "H")):
        a, b = pair if tops[pair[0], 1] >= tops[pair[1], 1] else pair[::-1]
        out["L" + kind] = chains[a]
        out["R" + kind] = chains[b]
    return out


def facing(rig: Rig) -> float:
    """Yaw of the rig's forward direction in its current ``base`` frame, radians.

    Fore legs by name ahead of the hind legs; without leg names, the pair of
    the four lowest chains nearer the highest other bone (the head).
    """
    pos = rig.rest_positions
    legs = legs_by_name(rig)
    if all(k in legs for k in LEGS):
        d = pos[[legs["LF"][0], legs["RF"][0]]].mean(0) - pos[[legs["LH"][0], legs["RH"][0]]].mean(
            0
        )
        return float(np.arctan2(d[1], d[0]))
    chains = _leaf_chains(rig)
    if len(chains) < 4:
        return 0.0
    feet = np.array([pos[c[-1], :2] for c in chains])
    centre = feet.mean(0)
    # The long axis of the four feet: fore pair at one end, hind at the other.
    _, _, vt = np.linalg.svd(feet - centre)
    axis = vt[0]
    in_legs = {b for c in chains for b in c}
    others = [b for b in range(len(rig)) if b not in in_legs]
    if others:
        head = max(others, key=lambda b: pos[b, 2])
        if (pos[head, :2] - centre) @ axis < 0:
            axis = -axis
    return float(np.arctan2(axis[1], axis[0]))


def _path(rig: Rig, a: int, b: int) -> list[int]:
    """Bones from ``a`` to ``b`` through their lowest common ancestor."""
    up_a = [a, *rig.ancestors(a)]
    up_b = [b, *rig.ancestors(b)]
    common = next(x for x in up_a if x in up_b)
    return up_a[: up_a.index(common) + 1] + list(reversed(up_b[: up_b.index(common)]))


def _subtree(rig: Rig, b: int) -> set[int]:
    out, todo = set(), [b]
    while todo:
        x = todo.pop()
        out.add(x)
        todo.extend(rig.children[x])
    return out


def _unsided(rig: Rig, b: int) -> int:
    """``b`` or its nearest ancestor without a side (``pelvis.L`` -> the spine bone)."""
    while b >= 0 and split_name(rig.names[b])[0] is not None and rig.parents[b] >= 0:
        b = int(rig.parents[b])
    return b


def _until_branch(rig: Rig, path: list[int]) -> tuple[int, ...]:
    out = []
    for b in path:
        out.append(b)
        if len(rig.children[b]) > 1:
            break
    return tuple(out)


def _bones(rig: Rig, names: Any, key: str, where: str) -> tuple[int, ...]:
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise InputError(f"{where}: {key} must be a list of bone names")
    out = []
    for n in names:
        if n not in rig.names:
            raise InputError(f"{where}: {key}: no bone {n!r} in {rig.source}")
        out.append(rig.index(n))
    return tuple(out)


def find_chains(rig: Rig, rig_map: dict[str, Any] | None = None, where: str = "rig map") -> Chains:
    """Spine, neck/head, tail and the four legs of a rig facing +x.

    Parameters
    ----------
    rig : Rig
    rig_map : dict or None
        Chains named by hand (:func:`load_rig_map`); the rest are found. Its
        ``forward`` (the file's facing axis) is :func:`~quadwalk.rig.gltf.read_rig`'s.
    where : str
        How messages name the map.

    Raises
    ------
    InputError
        One line naming the leg it cannot find and the bones it saw, or a
        map naming a bone the rig lacks.
    """
    m = dict(rig_map or {})
    m.pop("forward", None)  # the file's facing axis, for read_rig
    unknown = sorted(set(m) - set(MAP_KEYS))
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r}; keys are {', '.join(MAP_KEYS)}")
    found = legs_by_name(rig)
    if not any(k in found for k in LEGS):
        found = legs_by_shape(rig)
    legs = []
    for leg in LEGS:
        bones = _bones(rig, m[leg], leg, where) if leg in m else found.get(leg)
        if bones is None:
            raise _missing(rig, leg)
        if len(bones) < 3:
            names = ", ".join(rig.names[b] for b in bones)
            raise InputError(
                f"{rig.source}: the {LEG_NAMES[leg]} leg ({leg}) has {len(bones)} bone(s) "
                f"({names}); a leg needs two segments and a foot bone"
            )
        for a, b in itertools.pairwise(bones):
            if rig.parents[b] != a:
                raise InputError(f"{where}: {leg}: {rig.names[b]} is not a child of {rig.names[a]}")
        legs.append(Leg(leg, tuple(int(b) for b in bones)))
    pos = rig.rest_positions
    h_att = _unsided(rig, int(rig.parents[legs[2].top]))
    f_att = _unsided(rig, int(rig.parents[legs[0].top]))
    if h_att < 0 or f_att < 0:
        raise InputError(f"{rig.source}: a leg starts at a root bone; legs need a spine above them")
    spine = (
        _bones(rig, m["spine"], "spine", where) if "spine" in m else tuple(_path(rig, h_att, f_att))
    )
    leg_bones = set().union(*(_subtree(rig, leg.top) for leg in legs))
    if "neck" in m:
        neck = _bones(rig, m["neck"], "neck", where)
    else:
        ahead = [
            b
            for b in _subtree(rig, spine[-1]) - leg_bones - set(spine)
            if split_name(rig.names[b])[0] is None
        ]
        neck = ()
        if ahead:
            heads = [b for b in ahead if split_name(rig.names[b])[1] in _HEAD]
            tip = heads[0] if heads else max(ahead, key=lambda b: pos[b, 0])
            path = _path(rig, spine[-1], tip)[1:]
            neck = _until_branch(rig, path) if not heads else tuple(path)
    trunk = tuple(reversed(rig.ancestors(spine[0])))
    if "tail" in m:
        tail = _bones(rig, m["tail"], "tail", where)
    else:
        taken = leg_bones | set(spine) | set(trunk)
        if neck:
            taken |= _subtree(rig, neck[0])
        behind = [
            b
            for b in range(len(rig))
            if b not in taken
            and split_name(rig.names[b])[0] is None
            and pos[b, 0] < pos[h_att, 0] - 1e-6
        ]
        tail = ()
        if behind:
            tip = min(behind, key=lambda b: pos[b, 0])
            path = [b for b in _path(rig, spine[0], tip) if b not in spine and b not in trunk]
            tail = _until_branch(rig, path)
    return Chains(tuple(spine), tuple(neck), tuple(tail), tuple(legs), trunk)  # type: ignore[arg-type]


def load_rig_map(file: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a rig map: a JSON object of chains by bone name (docs/rigs.md)."""
    from quadwalk.util import parse_json, read_text

    name = os.fspath(file)
    text = read_text(name)  # its errors name the file already
    try:
        data = parse_json(text)
    except InputError as e:
        raise e.prefixed(f"{name}: ") from None
    if not isinstance(data, dict):
        raise InputError(f'{name}: a rig map is a JSON object like {{"LF": [...], ...}}')
    return data


def chains_json(rig: Rig, chains: Chains) -> str:
    """The chains as a rig map (a starting point to edit by hand)."""
    return json.dumps(chains.named(rig), indent=1)


def leg_points(rig: Rig, leg: Leg) -> NDArray[np.float64]:
    """Rest positions of a leg's joints, top to foot, shape (n, 3), quadwalk world."""
    return rig.rest_positions[list(leg.bones)]
