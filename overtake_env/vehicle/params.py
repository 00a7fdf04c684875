"""Vehicle parameters: one YAML file per vehicle under ``configs/vehicles/``.

:class:`VehicleParams` exposes every key of ``vehicle-models.md`` section 4 as an attribute of the same
name (SI units). The DSTP tyre keys (``dstp_*``) may be left out of a file; :func:`load_vehicle` then
derives them from the Pacejka '89 lateral set at the static axle loads (section 1), so that both models
share one tyre and agree in the linear range.

The compiled kernels read parameters from a flat ``float64`` vector (:meth:`VehicleParams.to_array`)
indexed by the :class:`P` enumeration, which numba treats as compile-time constants.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from overtake_env.config import (
    ConfigError,
    apply_overrides,
    build,
    find_config,
    load_yaml,
    spec,
)

__all__ = ["P", "VehicleParams", "derive_dstp_tyre",
           "load_vehicle"]

#: Least share of the wheelbase from the CG to either axle (each axle carries at least this share of
#: the weight: road vehicles carry 35-70 % on the front axle).
MIN_AXLE_SHARE = 0.1

GRAVITY = 9.81  # g [m/s²]
#: Plausibility limits of :meth:`VehicleParams._check`: roll natural frequency [Hz], roll damping
#: ratio, and peak drive force over the weight (no road vehicle is near them; beyond them the full
#: model's roll and wheel-spin modes are too fast for its integration step).
MAX_ROLL_FREQUENCY = 10.0
MAX_ROLL_DAMPING_RATIO = 5.0
MAX_DRIVE_ACCEL = 5.0

@dataclass(frozen=True, kw_only=True)
class VehicleParams:
    """Parameters of one vehicle, shared by the DSTP and the full model (SI units).

    The ranges are those of road vehicles from a light car to a heavy truck (mass 100–60 000 kg, ...):
    inside them every combination that passes the consistency checks of ``_check`` integrates to
    finite states (``tests/test_dstp.py`` drives the corners of the ranges).
    """

    name: str = spec("vehicle", doc="display name")
    mass: float = spec(lo=100.0, hi=60000.0, unit="kg", doc="m, total mass")
    yaw_inertia: float = spec(lo=10.0, hi=1e6, unit="kg m²", doc="J_z")
    cg_to_front: float = spec(lo=0.0, hi=10.0, unit="m", doc="a, CG to front axle")
    cg_to_rear: float = spec(lo=0.0, hi=10.0, unit="m", doc="b, CG to rear axle")
    track_front: float = spec(lo=0.5, hi=3.5, unit="m", doc="T_f")
    track_rear: float = spec(lo=0.5, hi=3.5, unit="m", doc="T_r")
    cg_height: float = spec(lo=0.0, hi=3.0, unit="m", doc="h_g")
    roll_inertia: float = spec(lo=1.0, hi=2e5, unit="kg m²", doc="J_x")
    roll_centre_front: float = spec(lo=0.0, hi=3.0, unit="m", doc="h_rc,f")
    roll_centre_rear: float = spec(lo=0.0, hi=3.0, unit="m", doc="h_rc,r")
    roll_stiffness_front: float = spec(lo=1e3, hi=1e7, unit="N m/rad", doc="K_f")
    roll_stiffness_rear: float = spec(lo=1e3, hi=1e7, unit="N m/rad", doc="K_r")
    roll_damping_front: float = spec(lo=0.0, hi=1e6, unit="N m s/rad", doc="C_f")
    roll_damping_rear: float = spec(lo=0.0, hi=1e6, unit="N m s/rad", doc="C_r")
    wheel_radius: float = spec(lo=0.15, hi=1.0, unit="m", doc="R_0, unloaded radius")
    wheel_inertia: float = spec(lo=0.05, hi=100.0, unit="kg m²", doc="I_w, per wheel")
    tyre_radial_stiffness: float = spec(lo=1e4, hi=1e8, unit="N/m", doc="k_z")
    road_friction: float = spec(lo=0.05, hi=2.0, doc="λ_μ, road adherence")
    drag_area: float = spec(lo=0.0, hi=20.0, unit="m²", doc="C_x A_f")
    air_density: float = spec(lo=0.0, hi=2.0, unit="kg/m³", doc="ρ")
    aero_centre_height: float = spec(lo=0.0, hi=5.0, unit="m", doc="h_a")
    rolling_f0: float = spec(lo=0.0, hi=0.5, doc="f0, rolling resistance coefficient")
    rolling_f2: float = spec(lo=0.0, hi=1e-3, unit="s²/m²", doc="f2, speed-squared rolling term")
    relaxation_long: float = spec(lo=0.1, hi=5.0, unit="m", doc="L_rel,L")
    relaxation_lat: float = spec(lo=0.1, hi=5.0, unit="m", doc="L_rel,T")
    motor_max_torque: float = spec(lo=1.0, hi=1e5, unit="N m", doc="T_max")
    motor_max_power: float = spec(lo=100.0, hi=5e6, unit="W", doc="P_max")
    motor_max_speed: float = spec(lo=10.0, hi=5000.0, unit="rad/s",
                                  doc="motor cut-off speed (torque tapers to 0 over its last 5 %)")
    gear_ratio: float = spec(lo=0.5, hi=50.0, doc="i_g, fixed reduction")
    driveline_efficiency: float = spec(lo=0.0, lo_open=True, hi=1.0, doc="η")
    brake_max_torque: float = spec(lo=0.0, hi=2e5, unit="N m", doc="C_b,max, all four wheels")
    brake_balance_front: float = spec(lo=0.0, hi=1.0, doc="share of brake torque at the front")
    traction_control: bool = spec(False, doc="full model: the drive torque is cut as the driven wheels "
                                              "near their force peak (off by default)")
    abs: bool = spec(False, doc="full model: anti-lock brakes, each wheel's brake torque is cut as it "
                                "nears its force peak (off by default)")
    slip_control_slope: float = spec(0.3, lo=0.05, hi=0.9,
                                     doc="g*: the slip controls act once the tyre's local slip stiffness "
                                         "falls below g* C_κ and cut the torque at the peak")
    max_steer: float = spec(lo=0.0, lo_open=True, hi=1.2, unit="rad", doc="δ_max, road wheel")
    max_steer_rate: float = spec(lo=0.01, hi=1000.0, unit="rad/s",
                                 doc="road-wheel rate limit (1000: an ideal actuator, for tests)")
    pacejka_a: tuple[float, ...] = spec(length=14,
                                        doc="Pacejka '89 lateral a0..a13 (F_z in kN, α in deg)")
    pacejka_b: tuple[float, ...] = spec(length=11,
                                        doc="Pacejka '89 longitudinal b0..b10 (F_z in kN, σ in %)")
    dstp_p2: float | None = spec(None, lo=0.1, hi=3.0, doc="p2 = C, shape factor")
    dstp_p4: float | None = spec(None, lo=-20.0, hi=1.0, doc="p4 = E, curvature factor")
    dstp_p3_front: float | None = spec(None, lo=0.1, hi=100.0, unit="1/rad", doc="p3_f = B_f")
    dstp_p3_rear: float | None = spec(None, lo=0.1, hi=100.0, unit="1/rad", doc="p3_r = B_r")
    dstp_mu_front: float | None = spec(None, lo=0.05, hi=3.0, doc="μ_f: p1_f = λ_μ μ_f F_zf")
    dstp_mu_rear: float | None = spec(None, lo=0.05, hi=3.0, doc="μ_r: p1_r = λ_μ μ_r F_zr")
    # Model constants (vehicle-models.md 1, 2.2, 2.5); kept here so a constant lives in one place.
    low_speed_blend: float = spec(2.0, lo=0.0, lo_open=True, hi=10.0, unit="m/s",
                                  doc="V_blend: below it the DSTP blends into the kinematic bicycle")
    standstill_speed: float = spec(0.2, lo=0.0, lo_open=True, hi=5.0, unit="m/s",
                                   doc="speed over which brake and rolling forces fade in (tanh)")
    slip_guard_speed: float = spec(0.1, lo=0.0, lo_open=True, hi=5.0, unit="m/s",
                                   doc="guard of the slip-ratio denominators (full model)")
    tyre_damping_ratio: float = spec(0.7, lo=0.0, hi=2.0,
                                     doc="ζ_0, damping ratio of each wheel's tread mode at standstill "
                                         "(full model, low-speed damping)")
    tyre_damping_speed: float = spec(2.0, lo=0.0, lo_open=True, hi=10.0, unit="m/s",
                                     doc="V_low: the low-speed tyre damping fades out between 0 and V_low")
    length: float = spec(lo=0.5, hi=30.0, unit="m", doc="body length (collisions, rendering)")
    width: float = spec(lo=0.5, hi=3.5, unit="m", doc="body width (collisions, rendering)")

    # ------------------------------------------------------------------ derived quantities
    @property
    def wheelbase(self) -> float:
        """L = a + b [m]."""
        return self.cg_to_front + self.cg_to_rear

    @property
    def static_axle_loads(self) -> tuple[float, float]:
        """(F_zf, F_zr) at rest [N]: m g b / L and m g a / L."""
        L = self.wheelbase
        return (self.mass * GRAVITY * self.cg_to_rear / L, self.mass * GRAVITY * self.cg_to_front / L)

    @property
    def motor_base_speed(self) -> float:
        """ω_base = P_max / T_max [rad/s]: above it the motor is power limited."""
        return self.motor_max_power / self.motor_max_torque

    @property
    def cornering_stiffness(self) -> tuple[float, float]:
        """(C_f, C_r) of the DSTP axles at the static loads and λ_μ [N/rad]: C_i = p1_i p2 p3_i."""
        Fzf, Fzr = self.static_axle_loads
        lam = self.road_friction
        mu_f, mu_r, p2 = self.dstp_mu_front, self.dstp_mu_rear, self.dstp_p2
        p3_f, p3_r = self.dstp_p3_front, self.dstp_p3_rear
        if mu_f is None or mu_r is None or p2 is None or p3_f is None or p3_r is None:
            raise ValueError(f"vehicle {self.name!r}: the DSTP tyre keys are not filled in "
                             "(load_vehicle derives them from pacejka_a)")
        return (lam * mu_f * Fzf * p2 * p3_f, lam * mu_r * Fzr * p2 * p3_r)

    @property
    def understeer_gradient(self) -> float:
        """K = m (b C_r − a C_f) / (L² C_f C_r) [s²/m²] of the linearised DSTP at the static loads
        (section 5); K > 0 is understeer."""
        Cf, Cr = self.cornering_stiffness
        a, b, L = self.cg_to_front, self.cg_to_rear, self.wheelbase
        return self.mass * (b * Cr - a * Cf) / (L**2 * Cf * Cr)

    def replace(self, **changes: Any) -> VehicleParams:
        """A validated copy with some keys changed (DSTP keys re-derived unless given)."""
        data = dataclasses.asdict(self)
        tyre_changed = any(k in changes for k in ("pacejka_a", "mass", "cg_to_front", "cg_to_rear"))
        if tyre_changed:
            for key in _DSTP_KEYS:
                if key not in changes:
                    data[key] = None
        data.update(changes)
        return _finish(build(VehicleParams, data, source=f"<{self.name}.replace>"),
                       source=f"<{self.name}.replace>")

    def to_array(self) -> np.ndarray:
        """Flat float64 vector read by the compiled kernels, indexed by :class:`P`."""
        out = np.empty(P.N_PARAMS, dtype=np.float64)
        for member in P:
            if member.name in ("PACEJKA_A", "PACEJKA_B", "N_PARAMS"):
                continue
            out[member] = float(getattr(self, member.name.lower()))
        out[P.PACEJKA_A: P.PACEJKA_A + 14] = self.pacejka_a
        out[P.PACEJKA_B: P.PACEJKA_B + 11] = self.pacejka_b
        return out

    # ------------------------------------------------------------------ validation
    def _depends(self, *keys: str) -> str:
        """The other keys a cross-check depends on, with their values (named in its error)."""
        return "; it depends on " + ", ".join(f"{k} = {getattr(self, k):g}" for k in keys)

    def _check(self) -> None:
        if not self.wheelbase > 0:
            raise ConfigError("cg_to_front + cg_to_rear must be positive", key="cg_to_front",
                              value=self.cg_to_front, expected=f"a + b > 0 (cg_to_rear = {self.cg_to_rear})")
        for key, length in (("cg_to_front", self.cg_to_front), ("cg_to_rear", self.cg_to_rear)):
            if length < MIN_AXLE_SHARE * self.wheelbase:  # an axle without load has no grip
                raise ConfigError("the CG must lie between the axles, each carrying at least "
                                  f"{MIN_AXLE_SHARE:.0%} of the weight", key=key, value=length,
                                  expected=f">= {MIN_AXLE_SHARE:g} L = "
                                           f"{MIN_AXLE_SHARE * self.wheelbase:.3g} m")
        for side in ("front", "rear"):
            h_rc = getattr(self, f"roll_centre_{side}")
            if h_rc >= self.cg_height and self.cg_height > 0:
                raise ConfigError("the roll centre must lie below the CG", key=f"roll_centre_{side}",
                                  value=h_rc, expected=f"< cg_height = {self.cg_height} m")
        Fz_max = max(self.static_axle_loads) / 2
        if self.wheel_radius - Fz_max / self.tyre_radial_stiffness <= 0.5 * self.wheel_radius:
            raise ConfigError("the tyre is too soft: the static deflection exceeds half the radius"
                              + self._depends("mass", "cg_to_front", "cg_to_rear", "wheel_radius"),
                              key="tyre_radial_stiffness", value=self.tyre_radial_stiffness,
                              expected=f"> {2 * Fz_max / self.wheel_radius:.0f} N/m")
        if self.pacejka_a[0] <= 0:
            raise ConfigError("shape factor must be positive", key="pacejka_a[0]",
                              value=self.pacejka_a[0], expected="a0 > 0")
        if self.pacejka_b[0] <= 0:
            raise ConfigError("shape factor must be positive", key="pacejka_b[0]",
                              value=self.pacejka_b[0], expected="b0 > 0")
        for load, where in ((self.static_axle_loads[0] / 2000, "front"),
                            (self.static_axle_loads[1] / 2000, "rear")):
            d_lat = (self.pacejka_a[1] * load + self.pacejka_a[2]) * load
            d_long = (self.pacejka_b[1] * load + self.pacejka_b[2]) * load
            if d_lat <= 0:
                raise ConfigError(f"the tyre has no lateral grip at the static {where} wheel load "
                                  f"({load:.2f} kN)" + self._depends("mass", "cg_to_front", "cg_to_rear"),
                                  key="pacejka_a", value=list(self.pacejka_a[:3]),
                                  expected="(a1 F_z + a2) F_z > 0")
            if d_long <= 0:
                raise ConfigError(f"the tyre has no longitudinal grip at the static {where} wheel "
                                  f"load ({load:.2f} kN)"
                                  + self._depends("mass", "cg_to_front", "cg_to_rear"), key="pacejka_b",
                                  value=list(self.pacejka_b[:3]), expected="(b1 F_z + b2) F_z > 0")
        # Plausibility of the dynamic modes (no road vehicle is outside; the full model's 2 ms step is
        # stable well inside): the roll mode and the peak drive force.
        lever = self.cg_height - (self.cg_to_rear * self.roll_centre_front + self.cg_to_front *
                                  self.roll_centre_rear) / self.wheelbase  # CG above the roll axis [m]
        K_roll = self.roll_stiffness_front + self.roll_stiffness_rear  # springs (gravity softens it)
        J_roll = self.roll_inertia + self.mass * lever**2
        f_roll = math.sqrt(K_roll / J_roll) / (2 * math.pi)
        if f_roll > MAX_ROLL_FREQUENCY:
            raise ConfigError(f"roll mode at {f_roll:.1f} Hz (cars: 1-3 Hz)" + self._depends(
                "roll_stiffness_front", "roll_stiffness_rear", "mass", "cg_height", "roll_centre_front",
                "roll_centre_rear"), key="roll_inertia",
                              value=self.roll_inertia,
                              expected=f"a roll frequency <= {MAX_ROLL_FREQUENCY} Hz")
        zeta = (self.roll_damping_front + self.roll_damping_rear) / (2 * math.sqrt(K_roll * J_roll))
        if zeta > MAX_ROLL_DAMPING_RATIO:
            raise ConfigError(f"roll damping ratio {zeta:.1f} (cars: 0.2-1)" + self._depends(
                "roll_stiffness_front", "roll_stiffness_rear", "roll_inertia", "mass", "cg_height"),
                key="roll_damping_front",
                              value=self.roll_damping_front,
                              expected=f"a damping ratio <= {MAX_ROLL_DAMPING_RATIO} with roll_damping_rear "
                                       f"= {self.roll_damping_rear}")
        drive = self.motor_max_torque * self.gear_ratio * self.driveline_efficiency / self.wheel_radius
        if drive > MAX_DRIVE_ACCEL * self.mass * GRAVITY:
            raise ConfigError(f"peak drive force {drive:.0f} N is {drive / (self.mass * GRAVITY):.1f} m g"
                              + self._depends("mass", "driveline_efficiency", "wheel_radius"),
                              key="motor_max_torque", value=self.motor_max_torque,
                              expected=f"T_max i_g η / R_0 <= {MAX_DRIVE_ACCEL:g} m g (gear_ratio = "
                                       f"{self.gear_ratio})")
        if self.motor_max_speed <= self.motor_base_speed * 0.5:
            raise ConfigError("motor cut-off speed below half its base speed P_max / T_max"
                              + self._depends("motor_max_power", "motor_max_torque"),
                              key="motor_max_speed", value=self.motor_max_speed,
                              expected=f"> {0.5 * self.motor_base_speed:.0f} rad/s")


_DSTP_KEYS = ("dstp_p2", "dstp_p4", "dstp_p3_front", "dstp_p3_rear", "dstp_mu_front", "dstp_mu_rear")


class P(enum.IntEnum):
    """Index of each parameter in :meth:`VehicleParams.to_array` (numba compile-time constants)."""

    MASS = 0
    YAW_INERTIA = 1
    CG_TO_FRONT = 2
    CG_TO_REAR = 3
    TRACK_FRONT = 4
    TRACK_REAR = 5
    CG_HEIGHT = 6
    ROLL_INERTIA = 7
    ROLL_CENTRE_FRONT = 8
    ROLL_CENTRE_REAR = 9
    ROLL_STIFFNESS_FRONT = 10
    ROLL_STIFFNESS_REAR = 11
    ROLL_DAMPING_FRONT = 12
    ROLL_DAMPING_REAR = 13
    WHEEL_RADIUS = 14
    WHEEL_INERTIA = 15
    TYRE_RADIAL_STIFFNESS = 16
    ROAD_FRICTION = 17
    DRAG_AREA = 18
    AIR_DENSITY = 19
    AERO_CENTRE_HEIGHT = 20
    ROLLING_F0 = 21
    ROLLING_F2 = 22
    RELAXATION_LONG = 23
    RELAXATION_LAT = 24
    MOTOR_MAX_TORQUE = 25
    MOTOR_MAX_POWER = 26
    MOTOR_MAX_SPEED = 27
    GEAR_RATIO = 28
    DRIVELINE_EFFICIENCY = 29
    BRAKE_MAX_TORQUE = 30
    BRAKE_BALANCE_FRONT = 31
    MAX_STEER = 32
    MAX_STEER_RATE = 33
    DSTP_P2 = 34
    DSTP_P4 = 35
    DSTP_P3_FRONT = 36
    DSTP_P3_REAR = 37
    DSTP_MU_FRONT = 38
    DSTP_MU_REAR = 39
    LOW_SPEED_BLEND = 40
    STANDSTILL_SPEED = 41
    SLIP_GUARD_SPEED = 42
    TYRE_DAMPING_RATIO = 43
    TYRE_DAMPING_SPEED = 44
    TRACTION_CONTROL = 45
    ABS = 46
    SLIP_CONTROL_SLOPE = 47
    PACEJKA_A = 48  # 14 values a0..a13
    PACEJKA_B = 62  # 11 values b0..b10
    N_PARAMS = 73


def derive_dstp_tyre(pacejka_a: tuple[float, ...], mass: float, cg_to_front: float,
                     cg_to_rear: float) -> dict[str, float]:
    """DSTP tyre coefficients from the Pacejka '89 lateral set at the static axle loads.

    Each axle carries two wheels at F_z,w = F_zi / 2. With F_z in kN (formula units of section 2.3):
    D_w = (a1 F_z + a2) F_z [N], BCD = a3 sin(2 atan(F_z / a4)) [N/deg], C = a0, B = BCD / (C D) [1/deg],
    E = a6 F_z + a7. Then μ_i = D_w / F_z,w (so p1_i = λ_μ μ_i F_zi is the axle's peak force at λ_μ),
    p3_i = B_i · 180/π [1/rad] (the DSTP takes α in rad), p2 = C, and p4 = E averaged over the two
    axles (the DSTP has one curvature factor). The derivation is at λ_μ = 1: μ_i and B_i describe the
    tyre, the road enters through λ_μ at run time.

    :return: the six ``dstp_*`` keys.
    """
    a = pacejka_a
    L = cg_to_front + cg_to_rear
    out: dict[str, float] = {"dstp_p2": float(a[0])}
    E = []
    for side, axle_load in (("front", mass * GRAVITY * cg_to_rear / L),
                            ("rear", mass * GRAVITY * cg_to_front / L)):
        Fz = axle_load / 2 / 1000.0  # wheel load [kN]
        D = (a[1] * Fz + a[2]) * Fz  # [N]
        BCD = a[3] * math.sin(2.0 * math.atan(Fz / a[4]))  # [N/deg]
        B = BCD / (a[0] * D)  # [1/deg]
        out[f"dstp_mu_{side}"] = D / (Fz * 1000.0)
        out[f"dstp_p3_{side}"] = B * 180.0 / math.pi
        E.append(a[6] * Fz + a[7])
    out["dstp_p4"] = float(min(sum(E) / 2, 1.0))
    return out


def _finish(params: VehicleParams, *, source: str) -> VehicleParams:
    """Fill the DSTP tyre keys that were left out, from the Pacejka '89 set."""
    missing = [k for k in _DSTP_KEYS if getattr(params, k) is None]
    if not missing:
        return params
    derived = derive_dstp_tyre(params.pacejka_a, params.mass, params.cg_to_front, params.cg_to_rear)
    meta = {f.name: f.metadata for f in dataclasses.fields(VehicleParams)}
    for key in missing:
        value = derived[key]
        lo, hi = meta[key].get("lo"), meta[key].get("hi")
        inside = math.isfinite(value) and (lo is None or value >= lo) and (hi is None or value <= hi)
        if not inside:
            raise ConfigError(f"the Pacejka '89 set (pacejka_a, at the static loads) gives an unusable DSTP "
                              f"tyre coefficient {key}", source=source, key="pacejka_a",
                              value=list(params.pacejka_a[:5]),
                              expected=f"{key} in [{lo}, {hi}] (or give {key} itself)")
    fill: dict[str, Any] = {k: derived[k] for k in missing}  # floats, for float | None fields
    return dataclasses.replace(params, **fill)


def load_vehicle(name: str | os.PathLike[str] = "compact_ev",
                 overrides: Mapping[str, Any] | list[str] | None = None) -> VehicleParams:
    """Load and validate a vehicle.

    :param name: a file name under ``configs/vehicles/`` without ``.yaml`` (``"compact_ev"``,
        ``"commonroad_ford_escort"``) or a path to a YAML file.
    :param overrides: keys to change, as a mapping or ``["mass=1600"]`` strings.
    :raises ConfigError: naming the file, key, value and what was expected.
    """
    path = find_config("vehicles", name)
    data = apply_overrides(load_yaml(path), overrides)
    return _finish(build(VehicleParams, data, source=str(path)), source=str(path))


def as_params(params: VehicleParams | str | Mapping[str, Any]) -> VehicleParams:
    """Accept a :class:`VehicleParams`, a vehicle name or a mapping of keys."""
    if isinstance(params, VehicleParams):
        return params
    if isinstance(params, str | os.PathLike):
        return load_vehicle(params)
    if isinstance(params, Mapping):
        return _finish(build(VehicleParams, params, source="<dict>"), source="<dict>")
    raise TypeError("params: expected VehicleParams, a vehicle name or a mapping, "
                    f"got {type(params).__name__}")
