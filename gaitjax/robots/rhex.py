"""RHex-like hexapod: six full-rotation hips, compliant rolling half-circle legs, DC motors with
a speed limit and a winding temperature.

The model (``models/rhex.xml``) follows the RHex seed's Fig. 1: a 0.48 x 0.22 x 0.125 m chassis,
hips 0.155 m above the ground standing, 7.0 kg (RHex 1.0); ``rhex-v1.5`` carries 1.2 kg more
(8.2 kg, section IV), added to the chassis by the batched override ``rhex.payload``.

Legs. RHex's legs are compliant half circles (the seed, section I: "compliant legs") that roll on
the ground in stance: the contact point moves along the arc as the hip turns, which changes the
leg's effective length and stiffness over the stance. Each leg here is a rigid half circle on two
passive joints at the hip, a radial slide (compression along the hip-toe chord) and a bend hinge
(tangential deflection), and touches the floor through two sphere-plane contact pairs: a sphere
of the arc's outer radius at the arc's centre ("roll", exact rolling of the arc) while the
circle's lowest point lies on the arc, the toe sphere otherwise (:meth:`Hexapod.act` switches the
rolling pair off, every tick, by its contact margin). Numbers and where they come from:

================================  ==============  =================================================
arc radius r (centre line)        0.0747 m        chosen (criterion below) from the seed's hip
                                                  height, 0.155 m standing (Fig. 1)
tread radius                      0.01 m          no source; a 2 cm thick leg (modelling choice)
hip to toe at rest, 2 r + tread   0.1594 m        RHex's legs are about 17 cm long (a public
                                                  description of RHex: "about 50 cm long, with
                                                  17 cm long legs", J. Lux, luxfamily.com)
radial stiffness                  2500 N/m        no source found (below)
radial damping                    8 N s/m         no source found (below)
bend stiffness                    64 N m/rad      no source found: 2500 N/m at the toe, 0.16 m
bend damping                      0.2 N m s/rad   no source found: 8 N s/m at the toe
leg mass                          0.1 kg          no source; 7.0 kg in all with the 6.4 kg chassis
================================  ==============  =================================================

No source we could read gives RHex's leg stiffness or damping as numbers (the seed names
"nonlinear springs and damping in the legs" as hard to model, section III; SimSect's leg
parameters were not found). The criteria, set before any gait was run on the new legs: keep the
previous model's radial spring (2500 N/m, 8 N s/m), so that the change of model is the leg's
geometry (rolling) and its new tangential compliance, not its stiffness; make the toe isotropic
(the bend hinge gives the radial stiffness and damping at the toe's lever); choose r so that,
standing on six legs, the hips are 0.155 m above the ground. The radial springs carry the 6.55 kg above them (chassis, hubs),
10.7 N or 4.3 mm each, and each contact sinks about 0.1 mm: 2 r + 0.01 - 0.0044 = 0.155.
Since no source fixes them, the four are sweepable (batched overrides of the six legs at once,
defaults the table's): ``leg.radial_k`` (N/m) and ``leg.radial_c`` (N s/m) set the slides'
``jnt_stiffness`` and ``dof_damping``, ``leg.bend_k`` (N m/rad) and ``leg.bend_c`` (N m s/rad)
the bend hinges'. The hip height standing follows the radial stiffness (the criterion above holds
at the default only).

Motors. Each hip has a 20 W brushed DC motor behind a 33:1 gearbox. At the output shaft:
torque constant k_t = 23.5 mN m/A x 33 = 0.776 N m/A, winding plus wiring resistance R = 2.5 ohm,
supply V = 24 V. The amplifier limits the current to 6 A (4.65 N m), and the supply voltage
limits torque at speed (the motor's torque-speed line):

    k_t (-V - k_t omega) / R  <=  tau  <=  k_t (V - k_t omega) / R                      (R1)

so the no-load speed is V / k_t = 30.9 rad/s. Each hip hinge also has a viscous loss of 0.02 N m
s/rad (``damping`` in models/rhex.xml, the gearbox's; no source gives it), sweepable as
``leg.hip_c``: at the no-load speed it would take 19 W from each hip, and it is where most of a
gait's mechanical work goes (gaitjax/studies/RHEX.md, "Where does the run's mechanical work go?").

The drive's viscous loss from its catalogue, (D1) (criterion written 2026-12-25, before any
rollout with it). The motor's catalogue gives its losses at no load: the no-load current I_0 at
the no-load speed n_0 (maxon "RE 25, 25 mm, graphite brushes, 20 Watt", order number 118752, the
winding whose torque constant matches ours, May 2017 edition, as transcribed in public notes:
k_t,m 23.4 mN m/A, I_0 36.9 mA, n_0 9560 rpm; not checked against the PDF here). Taking that loss
torque as viscous and referring it to the output through the 33:1 gear,

    c_hip = N k_t,m I_0 / (2 pi n_0 / (60 N)) = 33 x 0.0234 x 0.0369 / 30.34 = 9.39e-4 N m s/rad   (D1)

that is 0.0285 N m at 30.3 rad/s. It takes the brushes' and bearings' friction as viscous, so
below the no-load speed it is low where that friction is Coulomb. The gearhead's own no-load loss
is not in the catalogue (none is counted), and its efficiency (75 % at best for two stages) is a
loss proportional to the torque carried, not to speed, so no viscous coefficient stands for it;
the model leaves it out. The shipped default stays 0.02 (every RHex result so far was measured with
it); the specs that use (D1) set ``leg.hip_c = 9.39e-4`` in their ``[fixed]``
(``sweeps/rhex_walk_fe_drive.toml``). Electrical power per motor is
``tau omega + R (tau / k_t)^2`` (no regeneration), as for every gaitjax robot; the total power of
the seed's f_e (footnote 6) adds a constant 15 W for the computer, amplifiers and sensors.

Motor heating (the seed's Table II, "maximum distance till motor overheating"): each winding is
one thermal node, (H1)-(H2) of :func:`gaitjax.robots.base.winding_temperature_step`,
``C_th dT/dt = I^2 R - (T - T_amb) / R_th`` with I = tau / k_t, integrated every tick by
:meth:`Hexapod.act` from the torque of that tick, from T = T_amb at the start. Its constants are
parameters (``thermal.*``, sweepable):

==================  ==========  ===================================================================
thermal.r_th        19.5 K/W    winding to ambient, 5.1 K/W winding-housing + 14.4 K/W
                                housing-ambient: maxon "RE 25, 25 mm, graphite brushes, 20 Watt"
                                catalogue page (maxon DC motor 153, April 2022 edition), lines 17-18
                                (as transcribed in public notes, not checked against the PDF here;
                                the 20 W brushed motor modelled here is taken to be of this class)
thermal.c_th        7.0 J/K     no source gives the winding's heat capacity or its thermal time
                                constant. Criterion (set before any run): the winding's copper
                                alone, a thin shell with the rotor inertia of the same page
                                (14.7 g cm^2, line 16) at a 9 mm mean radius (assumed, inside the
                                25 mm housing): 18 g x 0.385 J/(g K). The housing's larger heat
                                capacity is left out, so the winding heats faster than in a
                                two-node model between its own and the motor's time constants
                                (conservative); R_th C_th = 136 s.
thermal.t_amb       25 degC     maxon's datasheet values hold at 25 degC ambient; indoor trials
thermal.t_max       125 degC    maximum permissible winding temperature of maxon's graphite-brush
                                RE motors (+125 degC in maxon RE datasheets)
==================  ==========  ===================================================================

Left out: the copper resistance's rise with temperature (+0.39 %/K), the wiring's share of R
(heated as if it were winding), the gearbox's losses. The metrics (:attr:`Hexapod.extra_metrics`):
``motor_temp_max``, the hottest winding at the end; ``overheat_distance``, the distance along
the initial heading (uphill on ``terrain.climb``) from the start of the rollout until the first
winding reaches ``thermal.t_max``, or the whole distance where none does; ``overheat_time``;
and the flag ``overheated``, which tells the two cases apart.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax.metrics import rhex as _mrhex
from gaitjax.params import MetricSpec, ParamSpec
from gaitjax.robots.base import DCMotor, ModelParam, MotorModel, Robot, winding_temperature_step  # noqa: F401
from gaitjax.terrain import Ground, terrain_params

#: leg order (actuator order): left front, middle, rear, then right front, middle, rear
LEGS = ("FL", "ML", "RL", "FR", "MR", "RR")
ARC_RADIUS = 0.0747  #: centre-line radius r of the half-circle legs (m)
TREAD = 0.01  #: radius of the leg's tread and toe sphere (m)
LEG_LENGTH = 2 * ARC_RADIUS + TREAD  #: hip axis to the bottom of the toe at rest (m), 0.1594
#: the leg touches the ground when its arc's centre (the foot site) is this high: the outer radius
FOOT_RADIUS = ARC_RADIUS + TREAD
STAND_HEIGHT = LEG_LENGTH  #: initial chassis height (m); it settles to 0.155 on the springs
RADIAL_STIFFNESS = 2500.0  #: N/m, the slide springs (models/rhex.xml)
BEND_STIFFNESS = 64.0  #: N m/rad, the bend hinges (models/rhex.xml)
CHASSIS_MASS = 6.4
V1_5_PAYLOAD = 1.2  #: RHex 1.5's extra mass (kg), section IV
#: contact margin (m) that switches a rolling pair off: contact only below 1 m of penetration
ROLL_OFF = -1.0
#: the thermal model's constants (module docstring): name -> (default, unit, lo, hi, doc)
THERMAL = {
    "r_th": (19.5, "K/W", 0.1, 1e3, "winding-to-ambient thermal resistance R_th of each hip motor, (H1)"),
    "c_th": (7.0, "J/K", 0.01, 1e5, "heat capacity C_th of each hip motor's winding, (H1)"),
    "t_amb": (25.0, "degC", -50.0, 100.0, "ambient temperature T_amb, and every winding's at the start"),
    "t_max": (125.0, "degC", 0.0, 400.0, "maximum winding temperature: a winding that reaches it has overheated"),
}

METRICS = (
    MetricSpec("motor_temp_max", "degC", "hottest hip-motor winding at the end of the rollout, (H1)-(H2)"),
    MetricSpec("overheat_distance", "m", "distance along the initial heading from the start until the first winding "
               "reached thermal.t_max; the whole distance where none did (overheated = 0)", lower_is_better=False),
    MetricSpec("overheat_time", "s", "time at which the first winding reached thermal.t_max, or the duration",
               lower_is_better=False),
    MetricSpec("overheated", "1", "a hip-motor winding reached thermal.t_max", kind="flag"),
)


class HeatAcc(NamedTuple):
    """The overheating record of one rollout (scalars unless noted)."""

    pos0: jax.Array  # (3,) base position at the start (m)
    heading: jax.Array  # (2,) unit initial heading
    hot: jax.Array  # bool: a winding has reached t_max
    d_hot: jax.Array  # distance at the first overheating (m)
    t_hot: jax.Array  # its time (s), inf before
    temp_max: jax.Array  # hottest winding after the last tick (degC)
    t_last: jax.Array  # end of the last tick (s)


@dataclass(frozen=True, eq=False)
class Hexapod(Robot):
    """A :class:`Robot` with what RHex adds: f_h's threshold, a bumpy ground, rolling legs and
    hot motors.

    Attributes:
      p_threshold: default per-motor power threshold of f_h, RHex eq. (7) (W).
      roll_geoms, toe_geoms: each leg's rolling sphere and toe sphere, leg order.
      roll_pairs, toe_pairs: their contact pairs with the floor, leg order.

    Physics hooks: the ground's bumps (:class:`gaitjax.terrain.Ground`) of this rollout's
    ``terrain.patch`` are drawn once (:meth:`physics_init`) and raise the floor under every leg
    contact every tick (:meth:`act`), with the height of ``terrain.kind``; :meth:`act` also
    switches each rolling pair on or off by where the arc's circle is lowest, and advances the
    windings' temperatures (H1)-(H2). The physics state is ``(waves, temperatures (nu,))``.
    """

    p_threshold: float | None = 10.0
    roll_geoms: tuple[str, ...] = ()
    toe_geoms: tuple[str, ...] = ()
    roll_pairs: tuple[str, ...] = ()
    toe_pairs: tuple[str, ...] = ()

    @property
    def foot_pairs(self) -> tuple[str, ...]:
        """Every leg-floor contact pair (the rolling ones, then the toes): what the aerial-phase
        metric (:mod:`gaitjax.metrics.trial`) reads the feet's contact from."""
        return self.roll_pairs + self.toe_pairs

    @property
    def foot_geoms(self) -> tuple[str, ...]:
        """The geoms of :attr:`foot_pairs`, in their order."""
        return self.roll_geoms + self.toe_geoms

    @functools.cached_property
    def ground(self) -> Ground:
        m = self.mj_model
        pairs = self.roll_pairs + self.toe_pairs
        geoms = self.roll_geoms + self.toe_geoms
        return Ground([m.pair(p).id for p in pairs], [m.geom(g).id for g in geoms])

    @functools.cached_property
    def roll_ids(self) -> tuple[np.ndarray, np.ndarray]:
        """(geom ids, pair ids) of the rolling spheres, leg order."""
        m = self.mj_model
        return (np.array([m.geom(g).id for g in self.roll_geoms]), np.array([m.pair(p).id for p in self.roll_pairs]))

    def on_arc(self, d) -> jax.Array:
        """(n_legs,) bool: the lowest point of each leg's circle lies on its arc (the forward half
        in the leg frame), so the rolling sphere's contact is the arc's. World down in the leg
        frame is -R^T e_z (R = geom_xmat), whose x component is -R[2, 0]."""
        rot = d.geom_xmat[jnp.asarray(self.roll_ids[0])].reshape(-1, 3, 3)
        return -rot[:, 2, 0] >= 0.0

    def physics_init(self, mx, d, params):
        waves = self.ground.init(params["terrain"]["patch"], d.qpos.dtype)
        temps = jnp.full((self.nu,), params["thermal"]["t_amb"], d.qpos.dtype)
        return waves, temps

    def act(self, mx, d, params, physics, sensors, targets):
        waves, temps = physics
        mx = self.ground.update(mx, d, waves, params["terrain"]["kind"], params["terrain"]["roughness"])
        off = jnp.where(self.on_arc(d), 0.0, ROLL_OFF).astype(mx.pair_margin.dtype)
        mx = mx.replace(pair_margin=mx.pair_margin.at[jnp.asarray(self.roll_ids[1])].add(off))
        th = params["thermal"]
        current = d.ctrl / self.motor.k_t  # the winding current of this tick's torque
        new = winding_temperature_step(temps, current, self.motor.resistance, th["r_th"], th["c_th"], th["t_amb"],
                                       float(self.mj_model.opt.timestep))
        return mx, d, (waves, jnp.where(jnp.isfinite(new), new, temps).astype(temps.dtype))

    # ---- the overheating metrics ------------------------------------------------------------
    @property
    def extra_metrics(self) -> tuple:
        return METRICS

    def metrics_init(self, mx, d, params, extras: bool):
        dtype = d.qpos.dtype
        q = d.qpos[3:7]
        yaw = jnp.arctan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        z = jnp.zeros((), dtype)
        return HeatAcc(d.qpos[:3], jnp.stack([jnp.cos(yaw), jnp.sin(yaw)]), jnp.array(False), z,
                       jnp.array(jnp.inf, dtype), jnp.asarray(params["thermal"]["t_amb"], dtype), z)

    def _progress(self, macc, pos):
        return (pos[0] - macc.pos0[0]) * macc.heading[0] + (pos[1] - macc.pos0[1]) * macc.heading[1]

    def metrics_update(self, params, macc, acc, tick, extras: bool):
        temps = tick.physics[1]
        t_end = tick.t + tick.dt
        hot, d_hot, t_hot = _mrhex.overheat_update(macc.hot, macc.d_hot, macc.t_hot, temps,
                                                    params["thermal"]["t_max"], self._progress(macc, acc.pos_last),
                                                    t_end)
        return macc._replace(hot=hot, d_hot=d_hot, t_hot=t_hot, temp_max=jnp.max(temps), t_last=t_end), acc

    def metrics_finalize(self, params, macc, acc, gait_state, extras: bool):
        dist = self._progress(macc, acc.pos_last)
        return {
            "motor_temp_max": macc.temp_max,
            "overheat_distance": _mrhex.overheat_distance(macc.hot, macc.d_hot, dist),
            "overheat_time": jnp.minimum(macc.t_hot, macc.t_last),
            "overheated": macc.hot.astype(jnp.int8),
        }, {}


def drive_viscous_loss(k_t_motor: float, i_no_load: float, n_no_load_rpm: float, ratio: float) -> float:
    """The viscous coefficient (N m s/rad, at the output) of a geared DC drive whose no-load
    loss is taken as viscous, (D1): the motor's no-load loss torque ``k_t_motor * i_no_load``
    (N m/A times A), referred to the output through ``ratio``, over the output's no-load speed
    (``n_no_load_rpm`` at the motor, rpm): ``N k_t I_0 / (2 pi n_0 / (60 N))``. At the no-load
    speed it dissipates the motor's no-load loss power ``k_t I_0 2 pi n_0 / 60``."""
    omega_out = 2.0 * math.pi * n_no_load_rpm / 60.0 / ratio
    return ratio * k_t_motor * i_no_load / omega_out  # (D1)


#: (D1) for the hips: maxon RE 25 20 W (118752: k_t 23.4 mN m/A, I_0 36.9 mA, n_0 9560 rpm), 33:1
HIP_C_DRIVE = drive_viscous_loss(0.0234, 0.0369, 9560.0, 33.0)


def stand_qpos() -> np.ndarray:
    """qpos (25,): chassis level at STAND_HEIGHT, legs' chords straight down, springs at rest
    (per leg: hip, bend, slide)."""
    q = np.zeros(7 + 3 * len(LEGS))
    q[2] = STAND_HEIGHT
    q[3] = 1.0
    return q


def _payload(chassis_id: int):
    def apply(mx, kg):
        m0 = mx.body_mass[chassis_id]
        scale = (m0 + kg) / m0  # the payload is spread like the chassis: inertia scales with mass
        return mx.replace(body_mass=mx.body_mass.at[chassis_id].add(kg),
                          body_inertia=mx.body_inertia.at[chassis_id].multiply(scale))

    return apply


#: the legs' passive joints as sweep parameters: name -> (joint suffix, field, unit, upper bound, doc)
LEG_PARAMS = {
    "radial_k": ("spring", "stiffness", "N/m", 1e5, "radial stiffness of each leg (its slide)"),
    "radial_c": ("spring", "damping", "N s/m", 1e3, "radial damping of each leg (its slide)"),
    "bend_k": ("bend", "stiffness", "N m/rad", 1e4, "bending stiffness of each leg (its hinge at the hip)"),
    "bend_c": ("bend", "damping", "N m s/rad", 1e2, "bending damping of each leg (its hinge at the hip)"),
    "hip_c": ("hip", "damping", "N m s/rad", 1e1, "viscous loss of each hip's gearbox (the hip hinge's damping)"),
}


def _joint_field(jnt_ids, dof_ids, field: str):
    """Set ``field`` (stiffness or damping) of the joints ``jnt_ids`` (their dofs ``dof_ids``)."""
    jnt = jnp.asarray(jnt_ids)
    dof = jnp.asarray(dof_ids)

    def apply(mx, v):
        if field == "stiffness":
            return mx.replace(jnt_stiffness=mx.jnt_stiffness.at[jnt].set(v))
        return mx.replace(dof_damping=mx.dof_damping.at[dof].set(v))

    return apply


def leg_params(m) -> tuple[ModelParam, ...]:
    """``leg.*``: the six legs' radial and bending stiffness and damping and their hips' viscous
    loss (``LEG_PARAMS``), their defaults read from the MJCF model ``m``."""
    out = []
    for name, (suffix, field, unit, hi, doc) in LEG_PARAMS.items():
        jnt = [int(m.joint(f"{leg}_{suffix}").id) for leg in LEGS]
        dof = [int(m.jnt_dofadr[j]) for j in jnt]
        values = {float(m.jnt_stiffness[j]) if field == "stiffness" else float(m.dof_damping[d]) for j, d in zip(jnt, dof)}
        if len(values) != 1:
            raise ValueError(f"models/rhex.xml: the six legs' {suffix} {field} differ ({sorted(values)})")
        out.append(ModelParam(ParamSpec(f"leg.{name}", round(values.pop(), 9), unit, 0.0, hi, doc),
                              _joint_field(jnt, dof, field)))
    return tuple(out)


def thermal_params() -> tuple[ModelParam, ...]:
    """The thermal model's constants as parameters (``thermal.*``; they change no model field)."""
    return tuple(ModelParam(ParamSpec(f"thermal.{k}", v, unit, lo, hi, doc), lambda mx, _: mx)
                 for k, (v, unit, lo, hi, doc) in THERMAL.items())


def _make(name: str, payload: float, description: str) -> Hexapod:
    roll_pairs = tuple(f"{leg}_roll_floor" for leg in LEGS)
    toe_pairs = tuple(f"{leg}_toe_floor" for leg in LEGS)
    r = Hexapod(
        name=name,
        xml="rhex.xml",
        description=description,
        legs=LEGS,
        leg_length=LEG_LENGTH,
        actuator_joints=tuple(f"{leg}_hip" for leg in LEGS),
        base_body="chassis",
        motor=DCMotor(k_t=0.776, resistance=2.5, torque_limit=4.65, regen=False, voltage=24.0),
        stand_qpos=stand_qpos,
        foot_sites=tuple(f"{leg}_foot" for leg in LEGS),  # at the arcs' centres (FOOT_RADIUS)
        foot_radius=FOOT_RADIUS,
        # lying on the chassis (centre 0.0625 m) is a posture of the hill-climbing gait, not a
        # fall; upside down or sunk through the floor is
        fall_height=0.04,
        fall_tilt=math.radians(70.0),
        # RHex eq. (1)'s PD gains: critically damped hips (reflected inertia ~2.3e-3 kg m^2)
        servo_defaults={"kp": 15.0, "kd": 0.35, "ki": 0.0, "tau": 0.0},
        p_electronics=15.0,
        p_threshold=10.0,
        roll_geoms=tuple(f"{leg}_roll" for leg in LEGS),
        toe_geoms=tuple(f"{leg}_toe" for leg in LEGS),
        roll_pairs=roll_pairs,
        toe_pairs=toe_pairs,
    )
    m = r.mj_model
    floor_pairs = [m.pair(p).id for p in roll_pairs + toe_pairs + ("chassis_floor",)]
    mps = (ModelParam(ParamSpec("rhex.payload", payload, "kg", 0.0, 20.0,
                                f"mass added to the {CHASSIS_MASS:g} kg chassis (RHex 1.5: {V1_5_PAYLOAD:g} kg)"),
                      _payload(int(m.body("chassis").id))),) + terrain_params(floor_pairs) + leg_params(m) + thermal_params()
    object.__setattr__(r, "model_params", mps)
    return r


RHEX = _make("rhex", 0.0, "RHex-like hexapod 1.0, 7.0 kg, six full-rotation hips, rolling compliant legs")
RHEX_V15 = _make("rhex-v1.5", V1_5_PAYLOAD, "RHex-like hexapod 1.5, 8.2 kg (1.2 kg payload on the chassis)")


__all__ = ["DCMotor", "Hexapod", "LEGS", "RHEX", "RHEX_V15"]
