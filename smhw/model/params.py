"""Parameters of one chain's servo loop, with the defaults that pass the human-likeness checks.

Every field can be set in a body config (``[loop]`` for all chains, ``[loop.chain.NAME]`` for one);
docs/model.md explains each and how the defaults were chosen.
"""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, model_validator

from smhw.tomlconf import Table


class LoopParams(Table):
    """The servo loop of one chain: sigmoid gain, output filter, joint-limit barrier, tolerances."""

    model_config = ConfigDict(allow_inf_nan=False)

    rate: float = Field(default=1000.0, gt=0, le=100_000, description="integration rate, Hz")
    gain_low: float = Field(default=3.0, gt=0, description="gain g far from the target, 1/s")
    gain_high: float = Field(default=25.0, gt=0, description="gain g at the target, 1/s")
    gain_knee: float = Field(default=0.2, gt=0, description="normalised error where g is halfway (eps_c)")
    gain_width: float = Field(
        default=0.1, gt=0, description="width s of the sigmoid's rise, in normalised error"
    )
    accuracy_exponent: float = Field(
        default=0.3,
        ge=0,
        description="p: a position target asked with accuracy W homes in with the gain "
        "g_lo + (g_hi - g_lo) min(1, W / (2 eps_c D))^p at the target (0: accuracy has no effect)",
    )
    filter_frequency: float = Field(
        default=15.0, gt=0, description="omega of the critically damped output filter, rad/s"
    )
    position_metric: Literal["dls", "transpose"] = Field(
        default="dls",
        description="dls: dq = -g J^T (J J^T + mu^2 I)^-1 e (straight, isotropic); "
        "transpose: dq = -g J^T e / reach^2",
    )
    damping: float = Field(
        default=0.05, gt=0, description="mu of the damped least squares, as a fraction of the chain's reach"
    )
    orientation_scale: float = Field(
        default=0.1, gt=0, description="m per rad: weight of orientation error against position"
    )
    limit_margin: float = Field(default=0.05, ge=0, description="barrier zone inside each joint limit, rad")
    limit_gain: float = Field(default=50.0, ge=0, description="barrier stiffness, 1/s")
    min_distance: float = Field(default=0.01, gt=0, description="floor of a position move's amplitude, m")
    min_angle: float = Field(
        default=0.05, gt=0, description="floor of an angular or orientation move's amplitude, rad"
    )
    tolerance: float = Field(default=0.005, gt=0, description="'target reached' radius for positions, m")
    angle_tolerance: float = Field(
        default=0.02, gt=0, description="'target reached' bound for angles and orientation, rad"
    )
    observe: Literal["internal", "measured"] = Field(
        default="internal",
        description="observation a = M(q) from the internal state or from measured joint angles",
    )

    @model_validator(mode="after")
    def _gain_rises(self) -> LoopParams:
        if self.gain_high < self.gain_low:
            raise ValueError(
                f"gain_high ({self.gain_high}) must be >= gain_low ({self.gain_low}): "
                "the gain rises near the target"
            )
        for name in ("gain_high", "limit_gain"):
            value = getattr(self, name)
            if value / self.rate > 0.5:
                raise ValueError(
                    f"{name} = {value} 1/s is too stiff for rate = {self.rate} Hz (explicit Euler needs "
                    f"{name} / rate <= 0.5): raise the rate to >= {2 * value:g} Hz or lower {name}"
                )
        return self
