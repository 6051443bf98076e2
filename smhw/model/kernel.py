"""The compiled servo loop: eq. 2.1 with the coarticulated target of eq. 2.2, for every chain at once.

Numba-compiled (``cache=True``, so a process loads the machine code instead of recompiling) and
written on the flat arrays of :mod:`smhw.model.layout`. :mod:`smhw.model.reference` is the same step
in plain numpy; the tests hold the two to the same numbers. Read that one first.

One step of chain c at time t (its own dt, from its own ``rate``):

1. observation q_o: the internal state q, or the measured angles if the chain observes them;
2. FK and Jacobians at q_o (position and orientation tasks);
3. blended targets: the chain of crossovers between successive targets (logistic for Gaussian
   weights, a C2 B-spline step for spline weights), at most WINDOW under way (more: the end with
   less share left is left out), per target kind;
4. gain g(eps) = g_lo + (g_hi - g_lo) / (1 + exp(-(eps_c - eps) / s)), eps = |error| / amplitude,
   g_hi blended like the amplitude (lowered for targets asked with an accuracy);
5. dq = -J^T (J J^T + mu^2 I)^-1 G e  (or -J^T G e / reach^2), minus g (q_o - q_t) on angle-targeted
   joints, minus the limit barrier; q += dt dq, clamped to the limits;
6. critically damped second-order filter of q, exactly discretised: the output y, v.
"""

from __future__ import annotations

import math

import numba

from smhw.model.layout import (
    ANGLES,
    CF_DT,
    CF_END,
    CF_F11,
    CF_F12,
    CF_F21,
    CF_F22,
    CF_G_LO,
    CF_GAIN_WIDTH,
    CF_KNEE,
    CF_LIMIT_GAIN,
    CF_MARGIN,
    CF_MIN_ANGLE,
    CF_MIN_DIST,
    CF_MU,
    CF_REACH,
    CF_RHO,
    CF_ROOT,
    CI_END_JOINT,
    CI_J0,
    CI_METRIC,
    CI_NJ,
    CI_OBSERVE,
    CI_ROOT_CHAIN,
    CI_ROOT_JOINT,
    CS_CURSOR,
    CS_DOMINANT,
    CS_HAS_MEAS,
    CS_STEPS,
    CSF_ERROR,
    CSF_T0,
    JF_AXIS,
    JF_HI,
    JF_LO,
    JF_ORIGIN,
    JI_ON_PATH,
    JI_PARENT,
    ORIENTATION,
    POSITION,
    ROW_D,
    ROW_G_HI,
    ROW_KERNEL,
    ROW_MID,
    ROW_VALUE,
    ROW_WIDTH,
    WINDOW,
)

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def sigmoid_gain(eps: float, lo: float, hi: float, knee: float, width: float) -> float:
    z = (knee - eps) / width
    if z > 50.0:
        z = 50.0
    elif z < -50.0:
        z = -50.0
    return lo + (hi - lo) / (1.0 + math.exp(-z))


@_jit
def _compose(pa, pb, out):  # type: ignore[no-untyped-def]
    """out = a * b for frames stored as 12 numbers (R row-major, p)."""
    for r in range(3):
        for c in range(3):
            out[3 * r + c] = pa[3 * r] * pb[c] + pa[3 * r + 1] * pb[3 + c] + pa[3 * r + 2] * pb[6 + c]
        out[9 + r] = pa[3 * r] * pb[9] + pa[3 * r + 1] * pb[10] + pa[3 * r + 2] * pb[11] + pa[9 + r]


@_jit
def _spin(frame, ax, ay, az, angle, out):  # type: ignore[no-untyped-def]
    """out = frame rotated about its local unit axis (ax, ay, az) by angle (Rodrigues)."""
    c = math.cos(angle)
    s = math.sin(angle)
    k = 1.0 - c
    m0 = c + ax * ax * k
    m1 = ax * ay * k - az * s
    m2 = ax * az * k + ay * s
    m3 = ay * ax * k + az * s
    m4 = c + ay * ay * k
    m5 = ay * az * k - ax * s
    m6 = az * ax * k - ay * s
    m7 = az * ay * k + ax * s
    m8 = c + az * az * k
    for r in range(3):
        a0 = frame[3 * r]
        a1 = frame[3 * r + 1]
        a2 = frame[3 * r + 2]
        out[3 * r] = a0 * m0 + a1 * m3 + a2 * m6
        out[3 * r + 1] = a0 * m1 + a1 * m4 + a2 * m7
        out[3 * r + 2] = a0 * m2 + a1 * m5 + a2 * m8
    out[9] = frame[9]
    out[10] = frame[10]
    out[11] = frame[11]


@_jit
def chain_fk(c, qv, chain_i, chain_f, joint_i, joint_f, before, after, base):  # type: ignore[no-untyped-def]
    """Frames of chain c's joints for the global joint vector qv (parents' frames must be current)."""
    j0 = chain_i[c, CI_J0]
    nj = chain_i[c, CI_NJ]
    if chain_i[c, CI_ROOT_CHAIN] >= 0:
        _compose(after[chain_i[c, CI_ROOT_JOINT]], chain_f[c, CF_ROOT : CF_ROOT + 12], base)
    else:
        for k in range(12):
            base[k] = chain_f[c, CF_ROOT + k]
    for j in range(j0, j0 + nj):
        par = joint_i[j, JI_PARENT]
        if par < 0:
            _compose(base, joint_f[j, JF_ORIGIN : JF_ORIGIN + 12], before[j])
        else:
            _compose(after[par], joint_f[j, JF_ORIGIN : JF_ORIGIN + 12], before[j])
        _spin(
            before[j],
            joint_f[j, JF_AXIS],
            joint_f[j, JF_AXIS + 1],
            joint_f[j, JF_AXIS + 2],
            qv[j],
            after[j],
        )


@_jit
def fk_from_body(c, qv, chain_i, chain_f, joint_i, joint_f, before, after, base):  # type: ignore[no-untyped-def]
    """Frames of chain c and of every chain it hangs from, top down, all for the joint vector qv."""
    depth = 0
    k = c
    while chain_i[k, CI_ROOT_CHAIN] >= 0:
        k = chain_i[k, CI_ROOT_CHAIN]
        depth += 1
    for level in range(depth, -1, -1):
        k = c
        for _ in range(level):
            k = chain_i[k, CI_ROOT_CHAIN]
        chain_fk(k, qv, chain_i, chain_f, joint_i, joint_f, before, after, base)


@_jit
def end_point(c, chain_i, chain_f, after, out):  # type: ignore[no-untyped-def]
    f = after[chain_i[c, CI_END_JOINT]]
    o = chain_f[c, CF_END : CF_END + 3]
    for r in range(3):
        out[r] = f[3 * r] * o[0] + f[3 * r + 1] * o[1] + f[3 * r + 2] * o[2] + f[9 + r]


@_jit
def crossover(row, t):  # type: ignore[no-untyped-def]
    """Share of the step from the previous row to this one at time t: a logistic in t, or the
    quadratic B-spline's distribution function (ROW_KERNEL 1; see reference.spline_step)."""
    z = (t - row[ROW_MID]) / row[ROW_WIDTH]
    if row[ROW_KERNEL] == 1.0:
        if z <= -1.5:
            return 0.0
        if z >= 1.5:
            return 1.0
        if z < -0.5:
            u = z + 1.5
            return u * u * u / 6.0
        if z > 0.5:
            u = 1.5 - z
            return 1.0 - u * u * u / 6.0
        return 0.5 + 0.75 * z - z * z * z / 3.0
    if z > 50.0:
        z = 50.0
    elif z < -50.0:
        z = -50.0
    return 1.0 / (1.0 + math.exp(-z))


@_jit
def blend(tgt, start, count, cursor, t, width, out, quaternion):  # type: ignore[no-untyped-def]
    """The virtual target at time t: returns (cursor, dominant row, blended amplitude D, blended gain
    at the target), value in out.

    ``cursor`` is the last row whose step is complete; the value is that row's plus the steps
    under way toward the following rows (each step's share is its crossover logistic), at most
    WINDOW of them; when more are under way, the oldest counts as done only once the newest
    outside the window has more share than the oldest has left (see coarticulation). Vectors
    superpose the steps exactly; quaternions are normalised-lerped step by step.
    """
    done = 1.0 - 1e-12
    while cursor + 1 < count and crossover(tgt[start + cursor + 1], t) >= done:
        cursor += 1
    while cursor + WINDOW + 1 < count:
        # more steps under way than the window holds: leave out whichever end has less share left
        # (the oldest counts as done only once the newest outside the window has more share)
        newest = crossover(tgt[start + cursor + WINDOW + 1], t)
        # a tie (targets evenly spaced put it exactly on a tick): the newest waits, here and in
        # the reference, whatever the last bit of the exponentials
        if newest <= 1e-12 or newest <= 1.0 - crossover(tgt[start + cursor + 1], t) + 1e-12:
            break
        cursor += 1
    row = tgt[start + cursor]
    for k in range(width):
        out[k] = row[ROW_VALUE + k]
    amp = row[ROW_D]
    g_hi = row[ROW_G_HI]
    dom = cursor
    for r in range(cursor + 1, min(count, cursor + WINDOW + 1)):
        f = crossover(tgt[start + r], t)
        if f <= 1e-12:
            break
        cur = tgt[start + r]
        prev = tgt[start + r - 1]
        if quaternion:
            dot = 0.0
            for k in range(4):
                dot += out[k] * cur[ROW_VALUE + k]
            sign = -1.0 if dot < 0.0 else 1.0
            n = 0.0
            for k in range(4):
                out[k] = (1.0 - f) * out[k] + f * sign * cur[ROW_VALUE + k]
                n += out[k] * out[k]
            n = math.sqrt(n)
            for k in range(4):
                out[k] /= n
        else:
            for k in range(width):
                out[k] += f * (cur[ROW_VALUE + k] - prev[ROW_VALUE + k])
        amp += f * (cur[ROW_D] - prev[ROW_D])
        g_hi += f * (cur[ROW_G_HI] - prev[ROW_G_HI])
        if f >= 0.5:
            dom = r
    return cursor, dom, amp, g_hi


@_jit
def _quat_columns(q, out):  # type: ignore[no-untyped-def]
    """Rotation matrix (row-major 9) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0] = 1 - 2 * (y * y + z * z)
    out[1] = 2 * (x * y - z * w)
    out[2] = 2 * (x * z + y * w)
    out[3] = 2 * (x * y + z * w)
    out[4] = 1 - 2 * (x * x + z * z)
    out[5] = 2 * (y * z - x * w)
    out[6] = 2 * (x * z - y * w)
    out[7] = 2 * (y * z + x * w)
    out[8] = 1 - 2 * (x * x + y * y)


@_jit
def orientation_error(frame, rt, out):  # type: ignore[no-untyped-def]
    """e_o = 1/2 sum_k rt_k x r_k over the columns of current and target rotation (~ the rotation vector)."""
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    for k in range(3):
        ax, ay, az = rt[k], rt[3 + k], rt[6 + k]
        bx, by, bz = frame[k], frame[3 + k], frame[6 + k]
        out[0] += 0.5 * (ay * bz - az * by)
        out[1] += 0.5 * (az * bx - ax * bz)
        out[2] += 0.5 * (ax * by - ay * bx)


@_jit
def _solve_spd(a, b, m):  # type: ignore[no-untyped-def]
    """Solve A x = b in place (b <- x); A is symmetric positive definite m x m, stored row-major with
    stride 6 in the flat array a (overwritten by its Cholesky factor)."""
    for i in range(m):
        for j in range(i + 1):
            s = a[6 * i + j]
            for k in range(j):
                s -= a[6 * i + k] * a[6 * j + k]
            if i == j:
                a[6 * i + i] = math.sqrt(s)
            else:
                a[6 * i + j] = s / a[6 * j + j]
    for i in range(m):
        s = b[i]
        for k in range(i):
            s -= a[6 * i + k] * b[k]
        b[i] = s / a[6 * i + i]
    for i in range(m - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, m):
            s -= a[6 * k + i] * b[k]
        b[i] = s / a[6 * i + i]


@_jit
def step_chain(  # type: ignore[no-untyped-def]
    c,
    t,
    chain_i,
    chain_f,
    joint_i,
    joint_f,
    q,
    y,
    v,
    qm,
    amask,
    before,
    after,
    cstate_i,
    cstate_f,
    tgt,
    seg,
    jac,
    work,
    dq,
    val,
):
    """One Euler step of chain c from time t (see the module docstring)."""
    j0 = chain_i[c, CI_J0]
    nj = chain_i[c, CI_NJ]
    cf = chain_f[c]
    dt = cf[CF_DT]
    measured = chain_i[c, CI_OBSERVE] == 1 and cstate_i[c, CS_HAS_MEAS] == 1
    qo = qm if measured else q
    pos_on = seg[c, POSITION, 1] > 1
    ori_on = seg[c, ORIENTATION, 1] > 1
    ang_on = seg[c, ANGLES, 1] > 1
    for k in range(nj):
        dq[k] = 0.0
    if pos_on or ori_on:
        fk_from_body(c, qo, chain_i, chain_f, joint_i, joint_f, before, after, work[0:12])
    if pos_on or ori_on:
        endj = chain_i[c, CI_END_JOINT]
        x = work[12:15]
        end_point(c, chain_i, chain_f, after, x)
        e = work[16:22]
        m = 0
        g_pos = 0.0
        g_ori = 0.0
        if pos_on:
            cur, dom, amp, g_hi = blend(
                tgt,
                seg[c, POSITION, 0],
                seg[c, POSITION, 1],
                cstate_i[c, CS_CURSOR + POSITION],
                t,
                3,
                val,
                False,
            )
            cstate_i[c, CS_CURSOR + POSITION] = cur
            cstate_i[c, CS_DOMINANT + POSITION] = dom
            if amp < cf[CF_MIN_DIST]:
                amp = cf[CF_MIN_DIST]
            for r in range(3):
                e[r] = x[r] - val[r]
            err = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            cstate_f[c, CSF_ERROR + POSITION] = err
            g_pos = sigmoid_gain(err / amp, cf[CF_G_LO], g_hi, cf[CF_KNEE], cf[CF_GAIN_WIDTH])
            m = 3
        if ori_on:
            cur, dom, amp, g_hi = blend(
                tgt,
                seg[c, ORIENTATION, 0],
                seg[c, ORIENTATION, 1],
                cstate_i[c, CS_CURSOR + ORIENTATION],
                t,
                4,
                val,
                True,
            )
            cstate_i[c, CS_CURSOR + ORIENTATION] = cur
            cstate_i[c, CS_DOMINANT + ORIENTATION] = dom
            if amp < cf[CF_MIN_ANGLE]:
                amp = cf[CF_MIN_ANGLE]
            rt = work[24:33]
            _quat_columns(val, rt)
            orientation_error(after[endj], rt, e[m : m + 3])
            err = math.sqrt(e[m] * e[m] + e[m + 1] * e[m + 1] + e[m + 2] * e[m + 2])
            cstate_f[c, CSF_ERROR + ORIENTATION] = err
            g_ori = sigmoid_gain(err / amp, cf[CF_G_LO], g_hi, cf[CF_KNEE], cf[CF_GAIN_WIDTH])
            m += 3
        # Jacobian rows: position (3), then orientation scaled by rho (3)
        for k in range(nj):
            for r in range(m):
                jac[r, k] = 0.0
        rho = cf[CF_RHO]
        for k in range(nj):
            j = j0 + k
            if joint_i[j, JI_ON_PATH] == 0:
                continue
            b = before[j]
            axx, axy, axz = joint_f[j, JF_AXIS], joint_f[j, JF_AXIS + 1], joint_f[j, JF_AXIS + 2]
            wx = b[0] * axx + b[1] * axy + b[2] * axz
            wy = b[3] * axx + b[4] * axy + b[5] * axz
            wz = b[6] * axx + b[7] * axy + b[8] * axz
            r0 = 0
            if pos_on:
                dx, dy, dz = x[0] - b[9], x[1] - b[10], x[2] - b[11]
                jac[0, k] = wy * dz - wz * dy
                jac[1, k] = wz * dx - wx * dz
                jac[2, k] = wx * dy - wy * dx
                r0 = 3
            if ori_on:
                jac[r0, k] = rho * wx
                jac[r0 + 1, k] = rho * wy
                jac[r0 + 2, k] = rho * wz
        # gained task error G e (orientation part scaled by rho like its rows)
        r0 = 0
        if pos_on:
            for r in range(3):
                e[r] *= g_pos
            r0 = 3
        if ori_on:
            for r in range(r0, r0 + 3):
                e[r] *= g_ori * rho
        if chain_i[c, CI_METRIC] == 0:
            a = work[34:70]
            mu2 = cf[CF_MU] * cf[CF_MU]
            for r in range(m):
                for s in range(r + 1):
                    acc = 0.0
                    for k in range(nj):
                        acc += jac[r, k] * jac[s, k]
                    if r == s:
                        acc += mu2
                    a[6 * r + s] = acc
                    a[6 * s + r] = acc
            _solve_spd(a, e, m)
            for k in range(nj):
                acc = 0.0
                for r in range(m):
                    acc += jac[r, k] * e[r]
                dq[k] -= acc
        else:
            # plain transpose: position by 1/reach^2 (so g is in 1/s), orientation unscaled (rows carry rho^2)
            inv_l2 = 1.0 / (cf[CF_REACH] * cf[CF_REACH])
            inv_r2 = 1.0 / (rho * rho)
            for k in range(nj):
                acc = 0.0
                r0 = 0
                if pos_on:
                    acc += (jac[0, k] * e[0] + jac[1, k] * e[1] + jac[2, k] * e[2]) * inv_l2
                    r0 = 3
                if ori_on:
                    acc += (
                        jac[r0, k] * e[r0] + jac[r0 + 1, k] * e[r0 + 1] + jac[r0 + 2, k] * e[r0 + 2]
                    ) * inv_r2
                dq[k] -= acc
    if ang_on:
        cur, dom, amp, g_hi = blend(
            tgt, seg[c, ANGLES, 0], seg[c, ANGLES, 1], cstate_i[c, CS_CURSOR + ANGLES], t, nj, val, False
        )
        cstate_i[c, CS_CURSOR + ANGLES] = cur
        cstate_i[c, CS_DOMINANT + ANGLES] = dom
        if amp < cf[CF_MIN_ANGLE]:
            amp = cf[CF_MIN_ANGLE]
        sq = 0.0
        for k in range(nj):
            if amask[j0 + k] > 0.0:
                d = qo[j0 + k] - val[k]
                sq += d * d
        err = math.sqrt(sq)
        cstate_f[c, CSF_ERROR + ANGLES] = err
        g = sigmoid_gain(err / amp, cf[CF_G_LO], g_hi, cf[CF_KNEE], cf[CF_GAIN_WIDTH])
        for k in range(nj):
            if amask[j0 + k] > 0.0:
                dq[k] -= g * (qo[j0 + k] - val[k])
    margin = cf[CF_MARGIN]
    kb = cf[CF_LIMIT_GAIN]
    f11, f12, f21, f22 = cf[CF_F11], cf[CF_F12], cf[CF_F21], cf[CF_F22]
    for k in range(nj):
        j = j0 + k
        lo = joint_f[j, JF_LO]
        hi = joint_f[j, JF_HI]
        qj = q[j]
        if qj > hi - margin:
            dq[k] -= kb * (qj - (hi - margin))
        elif qj < lo + margin:
            dq[k] -= kb * (qj - (lo + margin))
        qj += dt * dq[k]
        if qj > hi:
            qj = hi
        elif qj < lo:
            qj = lo
        q[j] = qj
        yj = f11 * y[j] + f12 * v[j] + (1.0 - f11) * qj
        vj = f21 * y[j] + f22 * v[j] - f21 * qj
        if yj > hi:
            yj = hi
            vj = 0.0
        elif yj < lo:
            yj = lo
            vj = 0.0
        y[j] = yj
        v[j] = vj


@_jit
def _active(c, chain_i, cstate_i, seg):  # type: ignore[no-untyped-def]
    """A chain with no target and no measurement to follow keeps its state exactly: skip its steps."""
    if seg[c, POSITION, 1] > 1 or seg[c, ORIENTATION, 1] > 1 or seg[c, ANGLES, 1] > 1:
        return True
    return chain_i[c, CI_OBSERVE] == 1 and cstate_i[c, CS_HAS_MEAS] == 1


@_jit
def advance(  # type: ignore[no-untyped-def]
    t_until,
    chain_i,
    chain_f,
    joint_i,
    joint_f,
    q,
    y,
    v,
    qm,
    amask,
    before,
    after,
    cstate_i,
    cstate_f,
    tgt,
    seg,
    jac,
    work,
    dq,
    val,
):
    """Run every chain's steps up to time t_until, interleaved in time order; returns the step count."""
    nc = chain_i.shape[0]
    done = 0
    while True:
        best = -1
        best_t = 0.0
        for c in range(nc):
            dt = chain_f[c, CF_DT]
            n = cstate_i[c, CS_STEPS]
            t_next = cstate_f[c, CSF_T0] + (n + 1) * dt
            if t_next <= t_until + 1e-9 * dt and (best < 0 or t_next < best_t - 1e-12):
                best = c
                best_t = t_next
        if best < 0:
            return done
        c = best
        t_step = cstate_f[c, CSF_T0] + cstate_i[c, CS_STEPS] * chain_f[c, CF_DT]
        if _active(c, chain_i, cstate_i, seg):
            step_chain(
                c,
                t_step,
                chain_i,
                chain_f,
                joint_i,
                joint_f,
                q,
                y,
                v,
                qm,
                amask,
                before,
                after,
                cstate_i,
                cstate_f,
                tgt,
                seg,
                jac,
                work,
                dq,
                val,
            )
        cstate_i[c, CS_STEPS] += 1
        done += 1


@_jit
def all_frames(qv, chain_i, chain_f, joint_i, joint_f, before, after, base):  # type: ignore[no-untyped-def]
    """Frames of every chain for the joint vector qv (chains are in parent-first order)."""
    for c in range(chain_i.shape[0]):
        chain_fk(c, qv, chain_i, chain_f, joint_i, joint_f, before, after, base)


@_jit
def record_row(t, chain_i, chain_f, joint_i, joint_f, y, yb, ya, work, out):  # type: ignore[no-untyped-def]
    """One CSV row: t, the filtered end point of every Cartesian chain, then every filtered joint angle."""
    out[0] = t
    all_frames(y, chain_i, chain_f, joint_i, joint_f, yb, ya, work[0:12])
    k = 1
    for c in range(chain_i.shape[0]):
        if chain_i[c, CI_END_JOINT] >= 0:
            end_point(c, chain_i, chain_f, ya, out[k : k + 3])
            k += 3
    for j in range(y.shape[0]):
        out[k + j] = y[j]


@_jit
def run_ticks(  # type: ignore[no-untyped-def]
    t_start,
    tick_dt,
    first_tick,
    n_ticks,
    every,
    rows,
    chain_i,
    chain_f,
    joint_i,
    joint_f,
    q,
    y,
    v,
    qm,
    amask,
    before,
    after,
    cstate_i,
    cstate_f,
    tgt,
    seg,
    jac,
    work,
    dq,
    val,
    yb,
    ya,
):
    """Offline generation: advance tick by tick, recording every ``every``-th tick into ``rows``.

    Tick k (k = first_tick .. first_tick + n_ticks - 1) ends at t_start + (k + 1) tick_dt.
    Returns the number of rows written.
    """
    written = 0
    for i in range(n_ticks):
        k = first_tick + i
        t = t_start + (k + 1) * tick_dt
        advance(
            t,
            chain_i,
            chain_f,
            joint_i,
            joint_f,
            q,
            y,
            v,
            qm,
            amask,
            before,
            after,
            cstate_i,
            cstate_f,
            tgt,
            seg,
            jac,
            work,
            dq,
            val,
        )
        if (k + 1) % every == 0:
            record_row(t, chain_i, chain_f, joint_i, joint_f, y, yb, ya, work, rows[written])
            written += 1
    return written
