"""Flat arrays for the compiled kernel: a :class:`~smhw.model.chains.Body` and its targets packed.

The kernel (:mod:`smhw.model.kernel`) reads only numbers; this module is the one place that says
which column holds what. Joints of all chains are numbered globally, chain after chain.

The kernel reads these numbers as compile-time constants, and numba's on-disk cache is keyed on
kernel.py's own text: after changing one here, delete smhw/model/__pycache__/kernel.*.nb[ci] (and
the link tree's in build/) or the cached machine code keeps the old value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smhw.model.chains import Body, Chain
from smhw.model.kinematics import ancestors

# target kinds
POSITION, ORIENTATION, ANGLES = 0, 1, 2
KINDS = ("position", "orientation", "angles")

# chain integer columns
CI_J0, CI_NJ, CI_ROOT_CHAIN, CI_ROOT_JOINT, CI_END_JOINT, CI_METRIC, CI_OBSERVE = range(7)
CI_COUNT = 7
# chain float columns
(
    CF_DT,
    CF_G_LO,
    CF_G_HI,
    CF_KNEE,
    CF_GAIN_WIDTH,
    CF_F11,
    CF_F12,
    CF_F21,
    CF_F22,
    CF_MARGIN,
    CF_LIMIT_GAIN,
) = range(11)
(CF_MIN_DIST, CF_MIN_ANGLE, CF_MU, CF_RHO, CF_REACH) = range(11, 16)
CF_ROOT = 16  # 12 numbers: rotation row-major then translation
CF_END = 28  # 3 numbers
CF_COUNT = 31
# joint columns
JI_PARENT, JI_ON_PATH = 0, 1
JF_ORIGIN = 0  # 12 numbers
JF_AXIS = 12  # 3 numbers
JF_LO, JF_HI = 15, 16
JF_COUNT = 17
# per-chain state
CS_STEPS = 0
CS_CURSOR = 1  # 3: one per kind
CS_DOMINANT = 4  # 3: one per kind
CS_HAS_MEAS = 7
CS_COUNT = 8
CSF_T0 = 0
CSF_ERROR = 1  # 3: last error per kind (m, rad, rad) of the observation against the blended target
CSF_COUNT = 4
# target rows
ROW_T, ROW_TAU, ROW_K, ROW_HOLD, ROW_D, ROW_ID, ROW_MID, ROW_WIDTH, ROW_KERNEL, ROW_G_HI = range(10)
"""A row's time, tau, K, hold, amplitude, target id, the crossover from the previous row to it
(its time ROW_MID, its width ROW_WIDTH and its shape ROW_KERNEL, one of :data:`KERNELS`), and the
gain at the target (ROW_G_HI: the loop's gain_high, lowered for a position asked with an
accuracy); see :mod:`smhw.model.coarticulation`."""
ROW_VALUE = 10
KERNELS = {"gaussian": 0, "spline": 1}
"""Shapes of a target's weight: eq. 2.2's Gaussian (a logistic crossover from the previous target,
ROW_WIDTH its scale) or a cubic B-spline (the crossover is a quadratic B-spline's distribution
function, ROW_WIDTH its knot spacing h)."""
WINDOW = 32
"""Most steps toward later targets the blend follows at once. When more are under way, whichever
end of them has less share left is left out (the oldest counts as done, or the newest has not
started yet), so what is left out is about exp(-WINDOW / 2 (gap / sigma)^2) of a step for Gaussian
targets ``gap`` apart: nothing at the gesture compiler's sigma = 0.4 gap (9 steps under way),
1e-7 at sigma = gap, 2 % at sigma = 2 gap. See :mod:`smhw.model.coarticulation`."""

METRICS = {"dls": 0, "transpose": 1}
OBSERVE = {"internal": 0, "measured": 1}


def frame12(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """A 4x4 transform as the 12 numbers the kernel stores (rotation row-major, then translation)."""
    return np.concatenate([m[:3, :3].reshape(9), m[:3, 3]])


def filter_coefficients(omega: float, dt: float) -> tuple[float, float, float, float]:
    """Exact discretisation of the critically damped filter y'' = w^2 (u - y) - 2 w y' over dt.

    With the input held over the step: ``y+ = f11 y + f12 v + (1 - f11) u`` and
    ``v+ = f21 y + f22 v - f21 u``. Exact, so stable for any dt.
    """
    e = math.exp(-omega * dt)
    return e * (1 + omega * dt), dt * e, -omega * omega * dt * e, e * (1 - omega * dt)


@dataclass(frozen=True)
class PackedBody:
    """The static arrays of a body."""

    chain_i: NDArray[np.int64]
    chain_f: NDArray[np.float64]
    joint_i: NDArray[np.int64]
    joint_f: NDArray[np.float64]
    offsets: tuple[int, ...]
    """First global joint index of each chain."""
    max_dof: int

    @property
    def n_joints(self) -> int:
        return int(self.joint_i.shape[0])


def _chain_row(body: Body, chain: Chain, j0: int, offsets: dict[str, int]) -> tuple[list[int], list[float]]:
    p = chain.loop
    dt = 1.0 / p.rate
    ci = [0] * CI_COUNT
    ci[CI_J0] = j0
    ci[CI_NJ] = chain.dof
    ci[CI_ROOT_CHAIN] = body.index(chain.root_chain) if chain.root_chain else -1
    ci[CI_ROOT_JOINT] = offsets[chain.root_chain] + chain.root_joint if chain.root_chain else -1
    ci[CI_END_JOINT] = j0 + chain.end_joint if chain.cartesian else -1
    ci[CI_METRIC] = METRICS[p.position_metric]
    ci[CI_OBSERVE] = OBSERVE[p.observe]
    cf = [0.0] * CF_COUNT
    cf[CF_DT] = dt
    cf[CF_G_LO], cf[CF_G_HI], cf[CF_KNEE], cf[CF_GAIN_WIDTH] = (
        p.gain_low,
        p.gain_high,
        p.gain_knee,
        p.gain_width,
    )
    cf[CF_F11], cf[CF_F12], cf[CF_F21], cf[CF_F22] = filter_coefficients(p.filter_frequency, dt)
    cf[CF_MARGIN], cf[CF_LIMIT_GAIN] = p.limit_margin, p.limit_gain
    cf[CF_MIN_DIST], cf[CF_MIN_ANGLE] = p.min_distance, p.min_angle
    cf[CF_REACH] = max(chain.reach, 1e-3)
    cf[CF_MU] = p.damping * cf[CF_REACH]
    cf[CF_RHO] = p.orientation_scale
    cf[CF_ROOT : CF_ROOT + 12] = frame12(chain.root_origin)
    cf[CF_END : CF_END + 3] = chain.end_offset
    return ci, cf


def pack_body(body: Body) -> PackedBody:
    offsets: dict[str, int] = {}
    j0 = 0
    for c in body.chains:
        offsets[c.name] = j0
        j0 += c.dof
    ci_rows, cf_rows, ji_rows, jf_rows = [], [], [], []
    for c in body.chains:
        ci, cf = _chain_row(body, c, offsets[c.name], offsets)
        ci_rows.append(ci)
        cf_rows.append(cf)
        path = set(ancestors(c, c.end_joint)) if c.cartesian else set()
        for k, j in enumerate(c.joints):
            ji_rows.append([offsets[c.name] + j.parent if j.parent >= 0 else -1, int(k in path)])
            jf = np.zeros(JF_COUNT)
            jf[JF_ORIGIN : JF_ORIGIN + 12] = frame12(j.origin)
            jf[JF_AXIS : JF_AXIS + 3] = j.axis
            jf[JF_LO], jf[JF_HI] = j.lower, j.upper
            jf_rows.append(jf)
    return PackedBody(
        chain_i=np.array(ci_rows, dtype=np.int64).reshape(-1, CI_COUNT),
        chain_f=np.array(cf_rows, dtype=np.float64).reshape(-1, CF_COUNT),
        joint_i=np.array(ji_rows, dtype=np.int64).reshape(-1, 2),
        joint_f=np.array(jf_rows, dtype=np.float64).reshape(-1, JF_COUNT),
        offsets=tuple(offsets[c.name] for c in body.chains),
        max_dof=max((c.dof for c in body.chains), default=1),
    )


def row_width(body: Body) -> int:
    """Columns of a target row: the header, then room for the widest value (quaternion or joint vector)."""
    return ROW_VALUE + max(4, *(c.dof for c in body.chains)) if body.chains else ROW_VALUE + 4
