"""The sensory-motor controller: what the runtime, the generator and the gesture tools drive.

Typical use (the model never reads a clock; the caller passes the time)::

    body = load_body("configs/human.toml")
    ctl = Controller(body)                        # rest pose at t = 0
    ctl.add(load_targets("reach.toml", body))
    for k in range(1, 201):                       # a 200 Hz bus; each chain integrates at its own rate
        ctl.observe("right_arm", measured)        # optional: chains with observe = "measured"
        ctl.advance(k / 200)
        command = ctl.angles("right_arm")         # filtered output q -> servos

Unreachable targets are reported with :class:`UnreachableTargetWarning` (Python ``warnings``),
and the chain ends at the nearest reachable point.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smhw.errors import SmhwError
from smhw.model import kernel, kinematics
from smhw.model.chains import Body, Chain
from smhw.model.coarticulation import Tracks
from smhw.model.layout import (
    ANGLES,
    CS_COUNT,
    CS_CURSOR,
    CS_DOMINANT,
    CS_HAS_MEAS,
    CS_STEPS,
    CSF_COUNT,
    CSF_T0,
    KINDS,
    ORIENTATION,
    POSITION,
    pack_body,
)
from smhw.model.rotations import quat_matrix
from smhw.model.targets import Target, TargetError, angle_problem, check_target

F64 = NDArray[np.float64]
Pose = Mapping[str, Mapping[str, float] | ArrayLike]
"""Joint angles by chain: a {joint: rad} mapping (joints not named keep their rest angle) or a full vector."""


class UnreachableTargetWarning(UserWarning):
    """A target lies outside its chain's reach; the chain will stop at the nearest reachable point."""


class ModelError(SmhwError, ValueError):
    """A call into the controller is wrong (unknown chain or joint, bad numbers, time going back)."""


@dataclass(frozen=True)
class ChainStatus:
    """How far a chain's filtered output is from the target it is pursuing."""

    t: float
    """Time of the chain's last step (s)."""
    target_id: int | None
    """Id of the target with the largest weight now (None: still on the start pose)."""
    position_error: float | None
    """m, filtered end point to that target's position (None: no position in that target)."""
    orientation_error: float | None
    """rad, filtered end frame to that target's orientation."""
    angle_error: float | None
    """rad, largest |q_out - q_target| over the joints that target names."""
    reached: bool
    """Every error above is within the chain's tolerance."""


def _no_end_point(chain: str) -> str:
    return f"chain {chain!r} has no end point (an angle-only chain)"


class Controller:
    """All chains of a body, each with its own servo loop (eq. 2.1) and coarticulated targets (eq. 2.2)."""

    def __init__(self, body: Body, *, t: float = 0.0, pose: Pose | None = None) -> None:
        self.body = body
        self.packed = pack_body(body)
        n = self.packed.n_joints
        nc = len(body.chains)
        self._slices = {
            c.name: slice(o, o + c.dof) for c, o in zip(body.chains, self.packed.offsets, strict=True)
        }
        self.q = np.zeros(n)
        """Internal state (rad), all chains, global joint order."""
        self.y = np.zeros(n)
        """Filtered output (rad): what goes to the servos."""
        self.v = np.zeros(n)
        """Velocity of the filtered output (rad/s)."""
        self.qm = np.zeros(n)
        self.before = np.zeros((n, 12))
        self.after = np.zeros((n, 12))
        self.cstate_i = np.zeros((nc, CS_COUNT), dtype=np.int64)
        self.cstate_f = np.zeros((nc, CSF_COUNT))
        w = max(self.packed.max_dof, 4)
        self._jac = np.zeros((6, self.packed.max_dof))
        self._work = np.zeros(80)
        self._dq = np.zeros(self.packed.max_dof)
        self._val = np.zeros(w)
        self._yb = np.zeros((n, 12))
        self._ya = np.zeros((n, 12))
        self._row_len = 1 + 3 * sum(1 for c in body.chains if c.cartesian) + n
        """The length of a :meth:`record_row` (asked for every cycle of a show)."""
        self.reset(t, pose)

    # ---- set-up ------------------------------------------------------------------------------

    def _chain(self, name: str) -> Chain:
        try:
            return self.body.chain(name)
        except KeyError:
            raise ModelError(
                f"unknown chain {name!r}; this body has {', '.join(self.body.chain_names)}"
            ) from None

    def _vector(self, chain: Chain, angles: Mapping[str, float] | ArrayLike, base: F64, what: str) -> F64:
        if isinstance(angles, Mapping):
            out = base.copy()
            for name, value in angles.items():
                try:
                    k = chain.joint_index(name)
                except KeyError:
                    raise ModelError(
                        f"{what}: unknown joint {name!r} of {chain.name!r}; "
                        f"it has {', '.join(chain.joint_names)}"
                    ) from None
                out[k] = float(value)
        else:
            out = np.array(angles, dtype=float).reshape(-1)
            if out.shape != (chain.dof,):
                raise ModelError(f"{what}: {chain.name!r} has {chain.dof} joints, got {out.shape[0]} angles")
        if not np.all(np.isfinite(out)):
            raise ModelError(f"{what}: angles for {chain.name!r} must be finite (got {out.tolist()})")
        return out

    def reset(self, t: float = 0.0, pose: Pose | None = None) -> None:
        """Start again at time ``t`` from ``pose`` (default: the rest pose), with no targets.

        A pose angle outside its joint's limits is refused, as a target's angles are (a pose in
        degrees by mistake would otherwise start the chain at a limit without a word).
        """
        if not math.isfinite(t):
            raise ModelError(f"start time must be finite (got {t})")
        q = np.concatenate([c.rest for c in self.body.chains]) if self.body.chains else np.zeros(0)
        for name, angles in (pose or {}).items():
            chain = self._chain(name)
            sl = self._slices[name]
            q[sl] = self._vector(chain, angles, q[sl], "pose")
            for joint, value in zip(chain.joints, q[sl].tolist(), strict=True):
                problem = angle_problem(joint, value)
                if problem:
                    raise ModelError(f"pose: {name}.{joint.name}: {problem}")
        self.q[:] = q
        self.y[:] = q
        self.v[:] = 0.0
        self.qm[:] = q
        self.cstate_i[:] = 0
        self.cstate_f[:] = 0.0
        self.cstate_f[:, CSF_T0] = t
        self._t0 = t
        self._t = t
        poses = self._poses(self.q)
        ends = {
            c.name: kinematics.end_frame(self.body, c.name, poses) for c in self.body.chains if c.cartesian
        }
        self.tracks = Tracks.start(self.body, t, self.q, ends, self.packed.offsets)
        self._tgt, self._seg = self.tracks.pack(self.cstate_i[:, CS_CURSOR : CS_CURSOR + 3])
        self._bind()
        kernel.all_frames(self.q, *self._static(), self.before, self.after, self._work[0:12])

    def _static(self) -> tuple[NDArray[np.int64], F64, NDArray[np.int64], F64]:
        p = self.packed
        return p.chain_i, p.chain_f, p.joint_i, p.joint_f

    def _poses(self, vec: F64) -> dict[str, F64]:
        return {name: vec[sl] for name, sl in self._slices.items()}

    # ---- targets -------------------------------------------------------------------------------

    def add(self, targets: Target | Iterable[Target]) -> list[int]:
        """Append targets (each chain's in time order); returns their ids. All are checked first."""
        batch = [targets] if isinstance(targets, Target) else list(targets)
        last: dict[tuple[str, int], float] = {}
        for tg in batch:
            try:
                check_target(self.body, tg)
            except TargetError as exc:
                raise ModelError(str(exc)) from None
            for kind, present in (
                (POSITION, tg.position),
                (ORIENTATION, tg.orientation),
                (ANGLES, tg.angles),
            ):
                if not present:
                    continue
                key = (tg.chain, kind)
                prev = last.get(key, self.tracks.last_time(tg.chain, kind))
                if prev is not None and tg.t <= prev:
                    raise ModelError(
                        f"target for {tg.chain!r} at t = {tg.t} is not after its previous one (t = {prev}): "
                        "times out of order"
                    )
                last[key] = tg.t
        ids = []
        for tg in batch:
            self._warn_if_unreachable(tg)
            ids.append(self.tracks.add(tg))
        return ids

    def _warn_if_unreachable(self, tg: Target) -> None:
        if tg.position is None:
            return
        chain = self.body.chain(tg.chain)
        root = kinematics.chain_root(self.body, chain.name, self._poses(self.q))
        first = kinematics.ancestors(chain, chain.end_joint)[-1]
        pose = kinematics.joint_frames(chain, self.q[self._slices[chain.name]], root)
        base = pose.before[first][:3, 3]
        dist = float(np.linalg.norm(np.array(tg.position) - base))
        if dist > chain.reach:
            where = f" (line {tg.line})" if tg.line else ""
            warnings.warn(
                UnreachableTargetWarning(
                    f"{chain.name} target at t = {tg.t}{where} is {dist:.3f} m from the chain's base, "
                    "beyond its "
                    f"reach of {chain.reach:.3f} m: the end point will stop at the nearest reachable point"
                ),
                stacklevel=3,
            )

    # ---- running -------------------------------------------------------------------------------

    @property
    def t(self) -> float:
        """The time the controller has been advanced to (s)."""
        return self._t

    def observe(self, chain: str, angles: Mapping[str, float] | ArrayLike) -> None:
        """Measured joint angles of a chain; used as the observation a = M(q_measured) by chains
        whose ``observe = "measured"``, from the next step on."""
        c = self._chain(chain)
        sl = self._slices[chain]
        self.qm[sl] = self._vector(c, angles, self.qm[sl], "observe")
        self.cstate_i[self.body.index(chain), CS_HAS_MEAS] = 1

    def advance(self, t: float) -> int:
        """Integrate every chain up to time ``t`` (each at its own rate); returns the number of steps run."""
        if not math.isfinite(t):
            raise ModelError(f"time must be finite (got {t})")
        if t < self._t - 1e-12:
            raise ModelError(f"time went backwards: advance({t}) after advance({self._t})")
        self._t = max(self._t, t)
        if self.tracks.dirty:
            self._repack()
        return self._run(t)

    def _repack(self) -> None:
        cursors = self.cstate_i[:, CS_CURSOR : CS_CURSOR + 3].copy()
        self._tgt, self._seg = self.tracks.pack(cursors)
        self.cstate_i[:, CS_CURSOR : CS_CURSOR + 3] = cursors
        self._bind()

    def _run(self, t: float) -> int:
        return int(kernel.advance(t, *self._kargs))

    def _bind(self) -> None:
        """The kernel's array arguments, gathered once (they change only on reset and repack)."""
        self._kargs = (
            *self._static(), self.q, self.y, self.v, self.qm, self.tracks.angle_mask, self.before, self.after,
            self.cstate_i, self.cstate_f, self._tgt, self._seg, self._jac, self._work, self._dq, self._val,
        )  # fmt: skip

    def run_ticks(self, tick_dt: float, first_tick: int, n_ticks: int, every: int, rows: F64) -> int:
        """Offline: run ticks ``first_tick ..`` (tick k ends at t0 + (k + 1) tick_dt) in the kernel,
        writing a :meth:`record_row` into ``rows`` every ``every``-th tick; returns the rows written."""
        if self.tracks.dirty:
            self._repack()
        args = (self._t0, tick_dt, first_tick, n_ticks, every, rows, *self._kargs, self._yb, self._ya)
        written = int(kernel.run_ticks(*args))
        self._t = self._t0 + (first_tick + n_ticks) * tick_dt
        return written

    def record_row(self) -> F64:
        """The current output as one row of :func:`smhw.model.recording.model_columns`."""
        out = np.zeros(self._row_len)
        kernel.record_row(self._t, *self._static(), self.y, self._yb, self._ya, self._work, out)
        return out

    # ---- outputs -------------------------------------------------------------------------------

    def slice(self, chain: str) -> slice:
        """Where a chain's joints sit in the global vectors ``q``, ``y``, ``v``."""
        self._chain(chain)
        return self._slices[chain]

    def angles(self, chain: str) -> F64:
        """Filtered output angles of a chain (rad), in joint order: the servo command."""
        return self.y[self.slice(chain)].copy()

    def velocities(self, chain: str) -> F64:
        """Velocity of the filtered output (rad/s)."""
        return self.v[self.slice(chain)].copy()

    def state(self, chain: str) -> F64:
        """Internal (unfiltered) state q of a chain (rad)."""
        return self.q[self.slice(chain)].copy()

    def joint_angles(self, chain: str) -> dict[str, float]:
        """Filtered output by joint name."""
        c = self._chain(chain)
        return dict(zip(c.joint_names, self.y[self._slices[chain]].tolist(), strict=True))

    def joint_velocities(self, chain: str) -> dict[str, float]:
        """Velocity of the filtered output by joint name (rad/s)."""
        c = self._chain(chain)
        return dict(zip(c.joint_names, self.v[self._slices[chain]].tolist(), strict=True))

    def angle(self, chain: str, joint: str) -> float:
        c = self._chain(chain)
        try:
            return float(self.y[self._slices[chain]][c.joint_index(joint)])
        except KeyError:
            raise ModelError(
                f"unknown joint {joint!r} of {chain!r}; it has {', '.join(c.joint_names)}"
            ) from None

    def end_point(self, chain: str, output: bool = True) -> F64:
        """End point of a Cartesian chain (m, body frame) for the filtered output (or the internal state)."""
        c = self._chain(chain)
        if not c.cartesian:
            raise ModelError(_no_end_point(chain))
        x, _ = self._end_frame(self.body.index(chain), self.y if output else self.q)
        return x

    def _end_frame(self, ci: int, vec: F64) -> tuple[F64, F64]:
        """End point and end rotation of chain ``ci`` for the joint vector ``vec`` (compiled FK)."""
        kernel.all_frames(vec, *self._static(), self._yb, self._ya, self._work[0:12])
        end = self.packed.offsets[ci] + self.body.chains[ci].end_joint
        rot = self._ya[end, :9].reshape(3, 3).copy()
        return rot @ self.body.chains[ci].end_offset + self._ya[end, 9:], rot

    def virtual_target(self, chain: str, t: float, kind: str = "position") -> F64:
        """The blended target of eq. 2.2 the chain pursues at time ``t`` (s, from its current step
        on): a position (m), a quaternion (w, x, y, z), or the joint vector of its angle track."""
        c = self._chain(chain)
        ci = self.body.index(c.name)
        try:
            k = KINDS.index(kind)
        except ValueError:
            raise ModelError(f"unknown target kind {kind!r}; use one of {', '.join(KINDS)}") from None
        if k != ANGLES and not c.cartesian:
            raise ModelError(_no_end_point(chain) + f": it has no {kind} target (ask for kind='angles')")
        if not math.isfinite(t):
            raise ModelError(f"virtual_target: time must be finite (got {t})")
        if self.tracks.dirty:
            self._repack()
        width = (3, 4, self.body.chains[ci].dof)[k]
        out = np.zeros(max(width, 4))
        start, count = (int(v) for v in self._seg[ci, k])
        kernel.blend(self._tgt, start, count, 0, float(t), width, out, k == ORIENTATION)
        return out[:width].copy()

    def chain_time(self, chain: str) -> float:
        """Time of the chain's last step."""
        ci = self.body.index(self._chain(chain).name)
        return float(self.cstate_f[ci, CSF_T0] + self.cstate_i[ci, CS_STEPS] / self.body.chains[ci].loop.rate)

    def target_errors(self, target_id: int) -> tuple[float | None, float | None, float | None]:
        """Errors (position m, orientation rad, largest angle rad) of the filtered output to a target."""
        try:
            ci, target, values = self.tracks.by_id[target_id]
        except KeyError:
            raise ModelError(f"no target with id {target_id} (or it is long past and forgotten)") from None
        chain = self.body.chains[ci]
        pos = ori = ang = None
        if chain.cartesian and (POSITION in values or ORIENTATION in values):
            x, r = self._end_frame(ci, self.y)
            if POSITION in values:
                pos = float(np.linalg.norm(x - values[POSITION]))
            if ORIENTATION in values:
                rt = quat_matrix(values[ORIENTATION])
                cosang = (np.trace(rt.T @ r) - 1.0) / 2.0
                ori = float(math.acos(max(-1.0, min(1.0, cosang))))
        if ANGLES in values and target.angles:
            yq = self.y[self._slices[chain.name]]
            idx = [chain.joint_index(n) for n in target.angles]
            ang = float(np.max(np.abs(yq[idx] - values[ANGLES][idx])))
        return pos, ori, ang

    def reached(self, target_id: int) -> bool:
        """True if the filtered output is within the chain's tolerances of that target (for a
        position asked with an accuracy W: within W / 2)."""
        entry = self.tracks.by_id.get(target_id)
        if entry is None:
            raise ModelError(f"no target with id {target_id}")
        ci, target = entry[0], entry[1]
        p = self.body.chains[ci].loop
        radius = p.tolerance if target.accuracy is None else 0.5 * target.accuracy
        pos, ori, ang = self.target_errors(target_id)
        return (
            (pos is None or pos <= radius)
            and (ori is None or ori <= p.angle_tolerance)
            and (ang is None or ang <= p.angle_tolerance)
        )

    def status(self, chain: str) -> ChainStatus:
        """The target a chain pursues now (largest weight) and how far its output is from it."""
        ci = self.body.index(self._chain(chain).name)
        best: int | None = None
        for kind in (POSITION, ORIENTATION, ANGLES):
            if self._seg[ci, kind, 1] > 1:
                ident = self.tracks.row_id(ci, kind, int(self.cstate_i[ci, CS_DOMINANT + kind]))
                if ident >= 0 and (best is None or ident > best):
                    best = ident
        if best is None:
            return ChainStatus(self.chain_time(chain), None, None, None, None, False)
        pos, ori, ang = self.target_errors(best)
        return ChainStatus(self.chain_time(chain), best, pos, ori, ang, self.reached(best))
