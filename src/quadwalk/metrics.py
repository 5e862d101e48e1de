"""What ``quadwalk check`` measures: the motion, from an Animation alone.

Every metric is computed from the animation's own arrays (and the path graph
it carries in ``path_json``), never from the generator's internals, so a file
written by anyone can be checked. Hard limits make ``quadwalk check`` exit 1.

* foot slide: largest horizontal displacement of a foot within one stance;
* stance height: largest ``|z|`` of a foot in stance;
* foot-target error: paw joint (forward kinematics) against ``foot_position``;
* body deviation: root joint against the path at ``s``;
* lean error: lean against eq. 5, ``atan(V^2 kappa / g)``, on steady arcs;
* step direction error: each step's chord against half the heading swept
  (eq. 4), for steps whose footholds lie on the same arc;
* duty factor and phase offsets measured per stride against the plan's, every
  stride's gait named from its footfalls (:mod:`quadwalk.strides`) against
  the planned gait, and per gait its strides, duty factor, flight and
  stride frequency against speed, and the transitions;
* feet on the ground (fewest) and static stability margin: signed distance of
  the body centre's ground projection to the support polygon (+ inside);
* joint angles against the anatomical limits; largest joint angular velocity.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.body.ik import JOINT_LIMITS, limit_violations
from quadwalk.body.skeleton import LEGS
from quadwalk.body.torso import LEAN_RAMP_TIME, steady_lean, wrap_angle
from quadwalk.path.segments import Path
from quadwalk.strides import Strides, strides, transitions

# A joint "pops" when it turns faster than any swing needs: 3000 deg/s is 50
# degrees in one frame at 60 fps. Swing-phase carpal folding peaks near 2000.
MAX_ANGULAR_VELOCITY = np.radians(3000.0)  # rad/s


@dataclass(frozen=True)
class Metric:
    """One measured quantity; ``limit`` is None for information-only rows."""

    name: str
    value: float
    unit: str
    limit: float | None = None
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.limit is None or bool(self.value <= self.limit)


@dataclass(frozen=True)
class Report:
    metrics: tuple[Metric, ...]

    @property
    def ok(self) -> bool:
        return all(m.ok for m in self.metrics)

    def __getitem__(self, name: str) -> Metric:
        for m in self.metrics:
            if m.name == name:
                return m
        raise KeyError(name)

    def table(self) -> str:
        rows = [f"{'metric':28} {'value':>12} {'unit':6} {'limit':>10}  status  detail"]
        for m in self.metrics:
            lim = "" if m.limit is None else f"{m.limit:.3g}"
            status = "  -  " if m.limit is None else ("ok" if m.ok else "FAIL")
            rows.append(f"{m.name:28} {m.value:12.4g} {m.unit:6} {lim:>10}  {status:6}  {m.detail}")
        rows.append("all hard limits met" if self.ok else "HARD LIMIT BROKEN")
        return "\n".join(rows)

    def to_dict(self) -> dict:
        return {"ok": self.ok, "metrics": [asdict(m) | {"ok": m.ok} for m in self.metrics]}


def stance_intervals(contact: NDArray[np.bool_]) -> NDArray[np.intp]:
    """Stance interval id per frame and leg, -1 in swing; shape (F, L)."""
    start = contact & ~np.vstack([np.zeros((1, contact.shape[1]), bool), contact[:-1]])
    ids = np.cumsum(start, axis=0) - 1
    return np.where(contact, ids, -1)


def foot_slide(anim: Animation) -> float:
    """Largest horizontal distance of a stance foot from where its stance began, metres."""
    c = anim.contact
    F = len(c)
    frame = np.arange(F)[:, None]
    start = c & ~np.vstack([np.zeros((1, 4), bool), c[:-1]])
    first = np.maximum.accumulate(np.where(start, frame, 0), axis=0)
    ref = np.take_along_axis(anim.foot_position[..., :2], first[..., None], axis=0)
    d = np.linalg.norm(anim.foot_position[..., :2] - ref, axis=-1)
    return float(np.max(np.where(c, d, 0.0), initial=0.0))


def path_of(anim: Animation) -> Path | None:
    """The path the animation walked (:attr:`Animation.path`), or None."""
    return anim.path


def _steady_arc_frames(anim: Animation, path: Path) -> NDArray[np.bool_]:
    seg, t, _ = path.locate(anim.s)
    # The lean is smoothed over LEAN_RAMP_TIME x speed; the top speed bounds
    # that window from above.
    margin = 0.5 * LEAN_RAMP_TIME * float(np.max(anim.speed)) + 0.05
    steady = path.is_arc[seg] & (t > margin) & (path.length[seg] - t > margin)
    # The speed must be constant over the whole window too (not speeding up
    # from a standing start, not between speed knots).
    moving = anim.speed > 0
    s, v = anim.s[moving], anim.speed[moving]
    for f in (-1.0, -0.5, 0.5, 1.0):
        near = np.interp(anim.s + f * margin, s, v) if s.size else anim.speed
        steady &= np.abs(near - anim.speed) < 1e-9
    return steady & moving


def step_direction_error(anim: Animation, path: Path) -> tuple[float, int]:
    """Largest |chord angle - swept/2| over steps on one arc, radians, and the step count."""
    worst, n = 0.0, 0
    ids = stance_intervals(anim.contact)
    for leg in range(4):
        k = ids[:, leg]
        first = np.flatnonzero(np.diff(np.concatenate([[-1], k])) > 0)
        first = first[k[first] >= 0]
        holds = anim.foot_position[first, leg, :2]
        if len(holds) < 2:
            continue
        s, _ = path.nearest(holds)
        seg, _, _ = path.locate(s)
        h = path.evaluate(s).heading
        a, b = slice(None, -1), slice(1, None)
        # Footholds past the ends of an open path lie on its straight
        # extensions, not on an arc; nearest() clamps them to the ends.
        inside = path.closed | ((s > 1e-9) & (s < path.total_length - 1e-9))
        same = (seg[a] == seg[b]) & path.is_arc[seg[a]] & (s[b] > s[a]) & inside[a] & inside[b]
        if not same.any():
            continue
        chord = holds[b] - holds[a]
        ang = wrap_angle(np.arctan2(chord[:, 1], chord[:, 0]) - h[a])
        swept = path.curvature[seg[a]] * (s[b] - s[a])
        err = np.abs(wrap_angle(ang - 0.5 * swept))[same]
        worst = max(worst, float(err.max()))
        n += int(same.sum())
    return worst, n


def gait_timing(anim: Animation) -> tuple[NDArray, NDArray]:
    """Measured duty factor and touch-down phase (mod 1) per leg, shape (4,) each."""
    c = anim.contact
    ph = anim.phase
    duty = np.full(4, np.nan)
    offs = np.full(4, np.nan)
    for leg in range(4):
        x = c[:, leg].astype(int)
        td = np.flatnonzero(np.diff(x) == 1) + 1
        lo = np.flatnonzero(np.diff(x) == -1) + 1
        if len(td) == 0 or len(lo) == 0:
            continue
        # Event phase halfway between the frames either side of it.
        p_td = 0.5 * (ph[td] + ph[td - 1])
        p_lo = 0.5 * (ph[lo] + ph[lo - 1])
        j = np.searchsorted(p_lo, p_td)
        ok = j < len(p_lo)
        if ok.any():
            duty[leg] = float(np.mean(p_lo[j[ok]] - p_td[ok]))
        offs[leg] = float(np.angle(np.mean(np.exp(2j * np.pi * p_td))) / (2 * np.pi) % 1.0)
    return duty, offs


def _walking_frames(anim: Animation, st: Strides) -> NDArray[np.bool_]:
    """Frames of strides the classifier names walks (a walk file: every frame)."""
    if set(anim.gait_names) == {"walk"}:
        return np.ones(anim.n_frames, bool)
    return st.frames_of("walk", anim.n_frames)


def gait_metrics(anim: Animation, st: Strides | None = None) -> list[Metric]:
    """Timing against the plan, and what each gait of the walk measures, stride by stride.

    * duty factor and phase offset errors: each steady stride's measured duty
      factors and limb phases against the planned ones at its start (strides
      within two strides of a planned gait change are left out: the legs
      retime there by design);
    * gait classification: the share of those strides whose footfalls the
      classifier (:mod:`quadwalk.strides`) names other than the plan's gait;
    * per gait: strides, duty factor, flight, stride frequency against speed;
    * the transitions, where the classified gait changes.

    ``st``: the animation's strides, if already split.
    """
    out: list[Metric] = []
    st = strides(anim.contact, anim.time, anim.speed) if st is None else st
    by_phase = strides(anim.contact, anim.time, anim.speed, clock=anim.phase)
    if len(st) == 0:
        return out
    planned = anim.frame_gait
    idx = anim.gait_index.astype(np.int64)
    changes = np.flatnonzero(np.diff(idx) != 0) + 1
    mid = (st.start + st.end) // 2
    # Strides more than two strides away from a planned change.
    if changes.size:
        near = np.abs(mid[:, None] - changes[None, :]).min(axis=1)
        steady = near > 2 * (st.end - st.start)
    else:
        steady = np.ones(len(st), bool)
    steady &= anim.speed[st.start] > 0  # not standing
    # Each leg's planned duty factor at its own touch-down within the stride.
    td = st.start[:, None] + np.round(np.nan_to_num(st.limb_phase) * (st.end - st.start)[:, None])
    duty_plan = anim.frame_duty[np.clip(td.astype(np.int64), 0, anim.n_frames - 1)]
    offs = anim.frame_offsets[st.start]
    phase_plan = (offs - offs[:, [2]]) % 1.0  # after the left hind, as measured
    if steady.any():
        # Events are known to a frame: the coarsest-sampled stride sets the tolerance.
        tol = 1.5 / float((st.end - st.start)[steady].min())
        derr = np.abs(by_phase.duty - duty_plan)[steady]
        perr = np.abs((by_phase.limb_phase - phase_plan + 0.5) % 1.0 - 0.5)[steady]
        worst = int(np.argmax(derr.max(axis=1)))
        out.append(
            Metric(
                "duty factor error", float(derr.max()), "cycle", tol,
                f"{int(steady.sum())} steady strides; worst measured "
                + " ".join(f"{LEGS[i]}={by_phase.duty[steady][worst, i]:.3f}" for i in range(4))
                + f" (plan {duty_plan[steady][worst].mean():.3f})",
            )
        )  # fmt: skip
        out.append(
            Metric(
                "phase offset error", float(np.nanmax(perr)), "cycle", tol,
                "limb phases after LH, measured against planned",
            )
        )  # fmt: skip
        plan_name = planned[mid][steady]
        named = st.gait[steady]
        wrong = (named != plan_name) & (named != "transition")
        out.append(
            Metric(
                "gait classification error", float(wrong.mean()), "share", 0.0,
                f"{int(wrong.sum())} of {int(steady.sum())} steady strides named other than "
                "planned by their footfalls",
            )
        )  # fmt: skip
    for name in dict.fromkeys(st.gait):
        if name == "transition":
            continue
        k = st.gait == name
        f, v = st.frequency[k], st.speed[k]
        out.append(
            Metric(
                f"{name}: strides", float(k.sum()), "", None,
                f"duty {st.duty[k].mean():.2f}, flight {st.flight[k].mean():.0%}, "
                f"{f.min():.2f}-{f.max():.2f} Hz at {v.min():.2f}-{v.max():.2f} m/s",
            )
        )  # fmt: skip
    moves = transitions(st, anim.s)
    out.append(
        Metric(
            "gait transitions", float(len(moves)), "", None,
            ", ".join(f"{a}->{b} at {s:.1f} m" for s, a, b in moves) or "none",
        )
    )  # fmt: skip
    return out


def stability(anim: Animation) -> tuple[NDArray, NDArray]:
    """Feet down and static stability margin per frame, shapes (F,), (F,) metres.

    The margin is the signed distance of the body centre's ground projection
    (``spine_mid``) to the support polygon of the feet in contact, + inside;
    with fewer than three feet down there is no polygon and it is minus the
    distance to the support line or point.
    """
    c = anim.contact
    order = [LEGS.index(x) for x in ("LF", "LH", "RH", "RF")]  # counter-clockwise
    P = anim.foot_position[:, order, :2]
    C = c[:, order]
    com = anim.joint_position[:, anim.skeleton.index("spine_mid"), :2]
    n = C.sum(axis=1)
    F = len(c)
    margin = np.full(F, np.inf)
    # Edge from each contact foot to the next contact foot, cyclically.
    for i in range(4):
        nxt = np.full(F, -1)
        for step in (3, 2, 1):
            j = (i + step) % 4
            nxt = np.where(C[:, j], j, nxt)
        has = C[:, i] & (nxt >= 0) & (nxt != i)
        a = P[:, i]
        b = np.take_along_axis(P, np.maximum(nxt, 0)[:, None, None].repeat(2, -1), 1)[:, 0]
        e = b - a
        L = np.linalg.norm(e, axis=-1)
        r = com - a
        cross = (e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0]) / np.where(L > 0, L, 1.0)
        margin = np.where(has & (n >= 3), np.minimum(margin, cross), margin)
        # Fewer than three feet: distance to the segment between the two.
        t = np.clip(np.einsum("fi,fi->f", r, e) / np.where(L > 0, L * L, 1.0), 0.0, 1.0)
        dist = np.linalg.norm(r - t[:, None] * e, axis=-1)
        margin = np.where(has & (n == 2), -dist, margin)
    one = n == 1
    if one.any():
        k = np.argmax(C, axis=1)
        margin = np.where(one, -np.linalg.norm(com - P[np.arange(F), k], axis=-1), margin)
    margin = np.where(n == 0, -np.inf, margin)
    return n, margin


def joint_angles(anim: Animation) -> dict[str, NDArray[np.float64]]:
    """Leg joint angles (the names of JOINT_LIMITS) from the local rotations, radians."""
    Q = anim.joint_rotation.astype(np.float64)
    idx = anim.skeleton.index
    out: dict[str, list] = {k: [] for k in JOINT_LIMITS}

    def hinge(q: NDArray) -> NDArray:
        # Local rotations after the first limb bone are about y by -delta.
        return -2.0 * np.arctan2(q[:, 1], q[:, 3])

    for leg in LEGS:
        fore = leg[1] == "F"
        first = Q[:, idx(f"{leg}_scapula" if fore else f"{leg}_femur")]
        x, y, z, w = first.T
        # R = Rx(alpha) Ry(-theta): alpha and theta from its entries.
        r00 = 1 - 2 * (y * y + z * z)
        r02 = 2 * (x * z + w * y)
        r11 = 1 - 2 * (x * x + z * z)
        r21 = 2 * (y * z + w * x)
        out["abduction"].append(np.arctan2(r21, r11))
        theta = -np.arctan2(r02, r00)
        if fore:
            out["scapula"].append(theta)
            out["shoulder"].append(hinge(Q[:, idx(f"{leg}_humerus")]))
            out["elbow"].append(hinge(Q[:, idx(f"{leg}_radius")]))
            out["carpus"].append(hinge(Q[:, idx(f"{leg}_metacarpus")]))
        else:
            out["hip"].append(theta)
            out["stifle"].append(hinge(Q[:, idx(f"{leg}_tibia")]))
            out["hock"].append(hinge(Q[:, idx(f"{leg}_metatarsus")]))
    for name in ("spine_front", "chest", "spine_rear", "pelvis"):
        q = Q[:, idx(name)]
        out["spine"].append(2.0 * np.arctan2(q[:, 2], q[:, 3]))
    return {k: np.concatenate(v) for k, v in out.items() if v}


def angular_velocity(anim: Animation) -> tuple[float, str]:
    """Largest joint angular velocity (rad/s) over frames and joints, and its joint."""
    Q = anim.joint_rotation.astype(np.float64)
    dots = np.abs(np.einsum("fjk,fjk->fj", Q[1:], Q[:-1]))
    ang = 2.0 * np.arccos(np.clip(dots, -1.0, 1.0)) * anim.fps
    ang[:, 0] = 0.0  # the root's rotation is the heading, not a joint
    j = int(np.argmax(ang.max(axis=0)))
    return float(ang.max()), anim.skeleton.names[j]


def check(anim: Animation) -> Report:
    """Measure the animation; see the module docstring for what and why."""
    m: list[Metric] = []
    c = anim.contact
    m.append(Metric("foot slide", foot_slide(anim), "m", 1e-6))
    z = np.abs(anim.foot_position[..., 2])
    m.append(Metric("stance foot height", float(np.max(np.where(c, z, 0.0))), "m", 1e-6))
    err = np.linalg.norm(anim.paw_position() - anim.foot_position, axis=-1)
    m.append(Metric("foot-target error", float(err.max()), "m", 1e-6))
    path = path_of(anim)
    if path is not None:
        p = path.evaluate(anim.s, extend=True).position
        dev = np.linalg.norm(anim.root_position[:, :2] - p, axis=-1)
        m.append(Metric("body deviation from path", float(dev.max()), "m", 1e-6))
        steady = _steady_arc_frames(anim, path)
        if steady.any():
            want = steady_lean(anim.speed, anim.curvature)
            e = np.degrees(np.abs(anim.lean - want)[steady]).max()
            m.append(
                Metric(
                    "lean error on steady arcs",
                    float(e),
                    "deg",
                    0.01,
                    f"{int(steady.sum())} frames",
                )
            )
        e4, n4 = step_direction_error(anim, path)
        if n4:
            m.append(
                Metric(
                    "step direction error (eq.4)",
                    float(np.degrees(e4)),
                    "deg",
                    0.01,
                    f"{n4} steps on arcs",
                )
            )
    m.append(Metric("largest lean", float(np.degrees(np.abs(anim.lean).max())), "deg"))
    st = strides(anim.contact, anim.time, anim.speed)
    m.extend(gait_metrics(anim, st))
    n, margin = stability(anim)
    walking = _walking_frames(anim, st)
    m.append(
        Metric(
            "fewest feet down",
            float(n.min()),
            "feet",
            None,
            f"mean {n.mean():.2f}" + ("; walk needs >= 2" if walking.any() else ""),
        )
    )
    if walking.any():
        short = max(0, 2 - int(n[walking].min()))
        m.append(
            Metric(
                "walk: feet-down shortfall", float(short), "feet", 0.0,
                f"{int(walking.sum())} frames of walking strides",
            )
        )  # fmt: skip
    stable = margin[n >= 3]
    if stable.size:
        m.append(
            Metric(
                "static stability margin",
                float(stable.min()),
                "m",
                None,
                f"statically stable {np.mean(margin > 0):.0%} of frames",
            )
        )
    else:  # a trot, a pace, a gallop: never three feet down, stable only dynamically
        m.append(
            Metric("static stability margin", 0.0, "m", None,
                   "never three feet down: not statically stable (a dynamic gait)")
        )  # fmt: skip
    excess = limit_violations(joint_angles(anim))
    where = max(excess, key=excess.__getitem__)
    worst = excess[where]
    where = where if worst > 0 else ""
    m.append(Metric("joint limit excess", float(np.degrees(worst)), "deg", 0.0, where))
    w, joint = angular_velocity(anim)
    m.append(
        Metric(
            "peak joint angular velocity",
            float(np.degrees(w)),
            "deg/s",
            float(np.degrees(MAX_ANGULAR_VELOCITY)),
            joint,
        )
    )
    return Report(tuple(m))
