"""The compiler: a program tree + a body -> finite-state machines (:mod:`smhw.motor.fsm`).

It binds the program to a body and checks everything it can before anything moves: parameter
values and their units, the chains, poses and joints a ``reach`` names (and the joints' limits),
loop tunings, feet and user events, loop counts, and loops that could spin without ever waiting.
Errors point at the program text (file:line:column) with a hint.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

from pydantic import ValidationError

from smhw.model.chains import Body, Chain
from smhw.model.params import LoopParams
from smhw.model.rotations import matrix_quat, rpy_matrix
from smhw.model.targets import DEFAULT_K, DEFAULT_TAU
from smhw.model.timing import movement_time
from smhw.motor.errors import ProgramError, Span, suggest
from smhw.motor.fsm import (
    Action,
    CompiledProgram,
    EmitSignal,
    Fork,
    Fsm,
    Guard,
    HoldTarget,
    IncCounter,
    SendTarget,
    SetCounter,
    State,
    Transition,
)
from smhw.motor.syntax import (
    DIM_NAMES,
    Await,
    BinOp,
    Choose,
    Cond,
    Dim,
    Emit,
    Expr,
    Hold,
    Loop,
    Name,
    Neg,
    Num,
    Parallel,
    Pose,
    Program,
    Reach,
    Seq,
    Stmt,
    Wait,
)
from smhw.motor.world import check_feet

Quantity = tuple[float, Dim]

MAX_LOOP_COUNT = 1_000_000


def compile_program(
    program: Program,
    body: Body,
    *,
    feet: str | Sequence[str] | Mapping[str, str] = (),
    params: Mapping[str, float] | None = None,
) -> CompiledProgram:
    """Bind ``program`` to ``body`` and compile every machine.

    ``feet`` are the foot names world events may use (``contact(left_foot)``): the body's own
    (``left_foot`` for its ``left_leg``, :func:`smhw.motor.world.default_feet`), or a mapping
    foot -> leg chain as a world file's ``feet`` gives; an unknown name is an error. ``params``
    overrides parameter values (SI units, e.g. ``{"steps": 8, "cycle": 1.2}``).
    """
    return _Compiler(program, body, tuple(check_feet(body, feet))).run(params or {})


class _Compiler:
    def __init__(self, program: Program, body: Body, feet: tuple[str, ...]) -> None:
        self.program = program
        self.body = body
        self.feet = feet
        self.env: dict[str, Quantity] = {}
        self.poses: dict[str, Pose] = {}
        self.machines: list[Fsm] = []
        self.emitted: set[str] = set()
        self.awaited: list[tuple[str, Span | None, str]] = []
        self.overridden: set[str] = set()
        """Parameters whose value came from ``params`` (``--set``), not from the text."""

    def error(
        self, span: Span | None, message: str, hint: str | None = None, where: str = ""
    ) -> ProgramError:
        return ProgramError(message, span, hint, context=where or f"program {self.program.name}")

    # ---- the whole program ---------------------------------------------------------------------

    def run(self, overrides: Mapping[str, float]) -> CompiledProgram:
        prog = self.program
        declared = [p.name for p in prog.params]
        for name in overrides:
            if name not in declared:
                raise self.error(
                    None,
                    f"unknown parameter {name!r} to set",
                    suggest(name, declared, "parameters in this program"),
                    where=prog.path,
                )
        for p in prog.params:
            if p.name in self.env:
                raise self.error(p.span, f"parameter '{p.name}' is declared twice")
            try:
                value, dim = self.eval(p.value)
            except ProgramError as exc:
                hint = self.override_hint([p.value])
                if hint is None or exc.span is None:
                    raise
                raise ProgramError(exc.reason, exc.span, hint) from None
            if p.name in overrides:
                self.overridden.add(p.name)
                value = float(overrides[p.name])
                if not math.isfinite(value):
                    raise self.error(
                        None, f"parameter {p.name!r} must be finite (got {value})", where=prog.path
                    )
            self.env[p.name] = (value, dim)
        tuned = self.tunes()
        for pose in prog.poses:
            if pose.name in self.poses:
                raise self.error(pose.span, f"pose '{pose.name}' is declared twice")
            self.check_pose_values(pose)
            self.poses[pose.name] = pose
        names = [m.name for m in prog.machines]
        for m in prog.machines:
            if names.count(m.name) > 1:
                raise self.error(m.span, f"machine '{m.name}' is declared twice")
        top = []
        for m in prog.machines:
            top.append(len(self.machines))
            self.machines.append(
                Fsm(m.name, (), 0)
            )  # placeholder: regions compiled inside take the next indices
            self.machines[top[-1]] = self.fsm(m.name, None, m.body, m.span)
        for name, span, where in self.awaited:
            if name not in self.emitted:
                raise self.error(
                    span,
                    f"no machine emits '{name}', so waiting for it would wait forever",
                    suggest(name, self.emitted, "the emitted events")
                    if self.emitted
                    else "add 'emit " + name + "' to the machine that should raise it",
                    where=where,
                )
        return CompiledProgram(
            prog.name,
            prog.path,
            tuple(self.machines),
            tuple(top),
            self.body,
            {k: v for k, (v, _) in self.env.items()},
            self.feet,
            tuned,
        )

    def tunes(self) -> dict[str, dict[str, float]]:
        fields = set(LoopParams.model_fields)
        numeric = {k for k, f in LoopParams.model_fields.items() if f.annotation is float}
        out: dict[str, dict[str, float]] = {}
        chains = {c.name: c for c in self.body.chains}
        for tune in self.program.tunes:
            settings: dict[str, Any] = {}
            for key, expr in tune.settings:
                if key not in fields:
                    raise self.error(
                        tune.span, f"unknown loop parameter '{key}'", suggest(key, fields, "loop parameters")
                    )
                if key not in numeric:
                    raise self.error(
                        tune.span, f"loop parameter '{key}' cannot be tuned by a program (numbers only)"
                    )
                settings[key] = self.eval_as(expr, "")
            for name in tune.chains:
                if name not in chains:
                    raise self.error(
                        tune.span, f"unknown chain '{name}'", suggest(name, chains, "this body's chains")
                    )
                current = chains[name].loop.model_dump()
                current.update(settings)
                try:
                    params = LoopParams.model_validate(current)
                except ValidationError as exc:
                    problems: list[str] = []
                    for e in exc.errors():
                        key = ".".join(str(part) for part in e["loc"])
                        msg = str(e["msg"]).removeprefix("Value error, ")
                        text = f"{key} = {current[key]:g}: {msg}" if key in settings else msg
                        if text not in problems:
                            problems.append(text)
                    raise self.error(
                        tune.span,
                        f"{name}: {'; '.join(problems)}",
                        self.override_hint([e for _, e in tune.settings]),
                    ) from None
                chains[name] = replace(chains[name], loop=params)
                out.setdefault(name, {}).update(settings)
        self.body = replace(self.body, chains=tuple(chains[c.name] for c in self.body.chains))
        return out

    def override_hint(self, exprs: Sequence[Expr]) -> str | None:
        """Which parameters these expressions use that were set from outside (``--set``), since
        the program's text alone does not explain the value."""
        used = sorted({n for e in exprs for n in _names(e) if n in self.overridden})
        if not used:
            return None
        values = ", ".join(f"{n} = {self.env[n][0]:g}" for n in used)
        return f"set from outside the program (smhw walk --set/--steps/--speed): {values}"

    # ---- expressions ---------------------------------------------------------------------------

    def eval(self, e: Expr) -> Quantity:
        if isinstance(e, Num):
            if not math.isfinite(e.value):
                raise self.error(e.span, "numbers must be finite")
            return e.value, e.dim
        if isinstance(e, Name):
            if e.name not in self.env:
                raise self.error(
                    e.span,
                    f"unknown parameter '{e.name}'",
                    suggest(e.name, self.env, "parameters declared above it")
                    if self.env
                    else f"no parameter is declared above it: declare it first ('param {e.name} = ...')",
                )
            return self.env[e.name]
        if isinstance(e, Neg):
            v, d = self.eval(e.operand)
            return -v, d
        assert isinstance(e, BinOp)
        a, da = self.eval(e.left)
        b, db = self.eval(e.right)
        if e.op in "+-":
            if da != db:
                raise self.error(
                    e.span,
                    f"cannot {'add' if e.op == '+' else 'subtract'} {DIM_NAMES[da]} and {DIM_NAMES[db]}",
                )
            return (a + b if e.op == "+" else a - b), da
        if e.op == "*":
            if da and db:
                raise self.error(e.span, f"cannot multiply {DIM_NAMES[da]} by {DIM_NAMES[db]}")
            return a * b, da or db
        if b == 0:
            raise self.error(e.span, "division by zero")
        if db and da != db:
            raise self.error(e.span, f"cannot divide {DIM_NAMES[da]} by {DIM_NAMES[db]}")
        return a / b, ("" if db else da)

    def eval_as(self, e: Expr, dim: Dim) -> float:
        """Evaluate, requiring dimension ``dim`` (a plain number is taken in SI units)."""
        v, d = self.eval(e)
        if d and d != dim:
            want = DIM_NAMES[dim] if dim else "a plain number"
            raise self.error(e.span, f"expected {want}, got {DIM_NAMES[d]}")
        return v

    def check_pose_values(self, pose: Pose) -> None:
        for _, e in pose.angles:
            self.eval_as(e, "rad")
        for e in pose.position or ():
            self.eval_as(e, "m")
        for e in pose.rpy or ():
            self.eval_as(e, "rad")

    # ---- machines ------------------------------------------------------------------------------

    def fsm(self, name: str, parent: str | None, body: Seq, span: Span | None) -> Fsm:
        b = _Builder(name, self.program.path)
        final = b.state("end", span, final=True)
        counters = [0]
        initial = self.stmt(body, final, b, counters)
        start = b.state("start", span)
        b.link(start, Guard("always"), initial)
        return Fsm(name, b.build(), 0, counters[0], parent)

    def stmt(self, s: Stmt, cont: int, b: _Builder, counters: list[int]) -> int:
        """Compile ``s`` so that it continues to state ``cont``; returns its entry state."""
        where = b.where(s.span)
        if isinstance(s, Seq):
            entry = cont
            for inner in reversed(s.body):
                entry = self.stmt(inner, entry, b, counters)
            return entry
        if isinstance(s, Reach):
            action = self.send(s, b)
            st = b.state(
                f"reach {s.chain} {s.pose}" + (" mirrored" if s.mirrored else ""),
                s.span,
                [action],
                waits=True,
            )
            for ev in s.until or (None,):
                if ev is None or (ev.kind == "reached" and ev.subject is None):
                    b.link(st, Guard("reached"), cont)
                elif ev.kind == "elapsed":
                    b.link(st, Guard("elapsed"), cont)
                else:
                    b.link(st, Guard("event", events=(self.event(ev, where),)), cont)
            return st
        if isinstance(s, Hold):
            chain = self.chain(s.chain, s.span)
            seconds = self.duration(s.duration)
            st = b.state(
                f"hold {chain.name} for {seconds:g} s", s.span, [HoldTarget(chain.name, seconds)], waits=True
            )
            b.link(st, Guard("after", seconds=seconds), cont)
            return st
        if isinstance(s, Wait):
            seconds = self.duration(s.duration)
            st = b.state(f"wait {seconds:g} s", s.span, waits=True)
            b.link(st, Guard("after", seconds=seconds), cont)
            return st
        if isinstance(s, Await):
            cond = self.cond(s.cond, where)
            st = b.state("await " + " or ".join(e.text() for e in cond), s.span, waits=True)
            b.link(st, Guard("event", events=cond), cont)
            return st
        if isinstance(s, Emit):
            self.emitted.add(s.name)
            st = b.state(f"emit {s.name}", s.span, [EmitSignal(s.name)])
            b.link(st, Guard("always"), cont)
            return st
        if isinstance(s, Loop):
            return self.loop(s, cont, b, counters)
        if isinstance(s, Parallel):
            regions = []
            for k, branch in enumerate(s.branches, start=1):
                tag = f"{s.mode}{s.span.line if s.span else len(self.machines)}"
                region_name = f"{b.name}.{tag}.{k}"
                while any(m.name == region_name for m in self.machines):
                    region_name += "'"
                index = len(self.machines)
                self.machines.append(Fsm(region_name, (), 0))  # placeholder keeps the index
                self.machines[index] = self.fsm(region_name, b.name, branch, branch.span or s.span)
                regions.append(index)
            label = f"{s.mode} ({len(regions)} branches)"
            st = b.state(label, s.span, [Fork(tuple(regions), s.mode)], waits=True)
            b.link(st, Guard("joined", mode=s.mode), cont)
            return st
        if isinstance(s, Choose):
            if not s.options:
                raise self.error(s.span, "'choose' needs at least one option")
            st = b.state("choose", s.span, waits=True)
            for opt in s.options:
                entry = self.stmt(opt.body, cont, b, counters)
                if opt.when is not None:
                    b.link(st, Guard("event", events=self.cond(opt.when, where)), entry)
                else:
                    assert opt.after is not None
                    b.link(st, Guard("after", seconds=self.duration(opt.after)), entry)
            return st
        raise TypeError(f"not a statement: {s!r}")

    def loop(self, s: Loop, cont: int, b: _Builder, counters: list[int]) -> int:
        if s.count is None:
            if _instant(s.body):
                raise self.error(
                    s.span,
                    "this loop never waits, so it would run forever within one control cycle",
                    "put a task that takes time in it (reach, wait, await, hold, choose)",
                )
            check = b.state("loop", s.span)
            body = self.stmt(s.body, check, b, counters)
            b.link(check, Guard("always"), body)
            return check
        count = self.eval_as(s.count, "")
        if count < 0 or count != int(count) or count > MAX_LOOP_COUNT:
            raise self.error(
                s.count.span or s.span,
                f"a loop count must be a whole number from 0 to {MAX_LOOP_COUNT} (got {count:g})",
            )
        k = counters[0]
        counters[0] += 1
        check = b.state(f"loop {int(count)} (check)", s.span)
        step = b.state(f"loop {int(count)} (next)", s.span, [IncCounter(k)])
        init = b.state(f"loop {int(count)}", s.span, [SetCounter(k)])
        body = self.stmt(s.body, step, b, counters)
        b.link(init, Guard("always"), check)
        b.link(check, Guard("count_below", counter=k, limit=int(count)), body)
        b.link(check, Guard("always"), cont)
        b.link(step, Guard("always"), check)
        return init

    # ---- pieces --------------------------------------------------------------------------------

    def chain(self, name: str, span: Span | None) -> Chain:
        try:
            return self.body.chain(name)
        except KeyError:
            raise self.error(
                span, f"unknown chain '{name}'", suggest(name, self.body.chain_names, "this body's chains")
            ) from None

    def duration(self, e: Expr) -> float:
        v = self.eval_as(e, "s")
        if v < 0:
            raise self.error(e.span, f"a duration must be >= 0 s (got {v:g})")
        return v

    def event(self, ev: Any, where: str) -> Any:
        if ev.kind in ("contact", "liftoff", "collision"):
            if ev.subject not in self.feet:
                raise self.error(
                    ev.span,
                    f"unknown foot '{ev.subject}'",
                    suggest(ev.subject, self.feet, "the world's feet")
                    if self.feet
                    else "this body has no legs with feet",
                    where=where,
                )
        elif ev.kind == "reached" and ev.subject is not None:
            self.chain(ev.subject, ev.span)
        elif ev.kind == "signal":
            self.awaited.append((ev.subject, ev.span, where))
        elif ev.kind in ("elapsed", "reached"):
            raise self.error(ev.span, f"'{ev.kind}' only ends a reach", where=where)
        return ev

    def cond(self, cond: Cond, where: str) -> Cond:
        return tuple(self.event(e, where) for e in cond)

    def send(self, s: Reach, b: _Builder) -> SendTarget:
        chain = self.chain(s.chain, s.span)
        if s.pose not in self.poses:
            raise self.error(
                s.span, f"unknown pose '{s.pose}'", suggest(s.pose, self.poses, "poses declared")
            )
        pose = self.poses[s.pose]
        within = self.duration(s.within) if s.within is not None else movement_time(chain.loop)
        if within <= 0:
            raise self.error(s.within.span if s.within else s.span, "'in' must be more than 0 s")
        tau = self.eval_as(s.tau, "") if s.tau is not None else DEFAULT_TAU
        k = self.eval_as(s.K, "") if s.K is not None else DEFAULT_K
        if tau <= 0 or k <= 0:
            raise self.error(s.span, f"tau and K must be > 0 (got tau {tau:g}, K {k:g})")
        if pose.position is not None:
            if not chain.cartesian:
                raise self.error(
                    s.span,
                    f"pose '{pose.name}' is a position but chain '{chain.name}' has no end point",
                    "give it a pose of joint angles",
                )
            x, y, z = (self.eval_as(e, "m") for e in pose.position)
            orientation = None
            if pose.rpy is not None:
                r, p, w = (self.eval_as(e, "rad") for e in pose.rpy)
                if s.mirrored:
                    r, w = -r, -w
                q = matrix_quat(rpy_matrix(_vec(r, p, w)))
                orientation = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
            return SendTarget(
                chain.name, pose.name, within, tau, k, None, (x, -y if s.mirrored else y, z), orientation
            )
        angles: dict[str, float] = {}
        for joint, e in pose.angles:
            if joint not in chain.joint_names:
                raise self.error(
                    s.span,
                    f"pose '{pose.name}' sets '{joint}', which chain '{chain.name}' does not have",
                    suggest(joint, chain.joint_names, f"{chain.name}'s joints"),
                )
            j = chain.joints[chain.joint_index(joint)]
            a = self.eval_as(e, "rad")
            if not j.lower <= a <= j.upper:
                raise self.error(
                    s.span,
                    f"pose '{pose.name}' puts {chain.name}.{joint} at {math.degrees(a):.1f} deg, "
                    "outside its limits "
                    f"[{math.degrees(j.lower):.1f}, {math.degrees(j.upper):.1f}] deg",
                )
            angles[joint] = a
        if not angles:
            raise self.error(pose.span, f"pose '{pose.name}' has no joint angles")
        return SendTarget(chain.name, pose.name, within, tau, k, angles)


def _vec(*xs: float) -> Any:
    import numpy as np

    return np.array(xs, dtype=float)


def _names(e: Expr) -> set[str]:
    """The parameters an expression uses."""
    if isinstance(e, Name):
        return {e.name}
    if isinstance(e, Neg):
        return _names(e.operand)
    if isinstance(e, BinOp):
        return _names(e.left) | _names(e.right)
    return set()


def _instant(s: Stmt) -> bool:
    """True if ``s`` can finish within the cycle it starts (it never waits)."""
    if isinstance(s, Emit):
        return True
    if isinstance(s, Seq):
        return all(_instant(x) for x in s.body)
    if isinstance(s, Loop):
        return s.count is not None and (_instant(s.body) or (isinstance(s.count, Num) and s.count.value == 0))
    return False


class _Builder:
    """Collects the states of one machine; state ids are their positions."""

    def __init__(self, name: str, path: str) -> None:
        self.name = name
        self.path = path
        self.labels: list[tuple[str, str, tuple[Action, ...], bool, bool]] = []
        self.links: dict[int, list[Transition]] = {}

    def where(self, span: Span | None) -> str:
        return span.where if span is not None else f"{self.path}: machine {self.name}"

    def state(
        self,
        label: str,
        span: Span | None,
        actions: Sequence[Action] = (),
        *,
        waits: bool = False,
        final: bool = False,
    ) -> int:
        self.labels.append((label, self.where(span), tuple(actions), waits, final))
        return len(self.labels) - 1

    def link(self, src: int, guard: Guard, dst: int) -> None:
        self.links.setdefault(src, []).append(Transition(guard, dst))

    def build(self) -> tuple[State, ...]:
        # renumber so the start state is 0 and the rest follow the program's order
        n = len(self.labels)
        order = [n - 1, *range(n - 2, -1, -1)]
        new = {old: i for i, old in enumerate(order)}
        out = []
        for old in order:
            label, where, actions, waits, final = self.labels[old]
            trans = tuple(Transition(t.guard, new[t.to]) for t in self.links.get(old, []))
            out.append(State(new[old], label, where, actions, trans, waits, final))
        return tuple(out)
