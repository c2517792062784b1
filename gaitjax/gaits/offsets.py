"""Master clock, stance phase offsets, force balancing and gait regulation (RiSE seed, II-IV).

The generator's state is the master clock phi and six stance phase offsets rho_i, all in turns
on the circle [0, 1) (the seed's P = S^1). Each leg plays the same normalized leg function
(RiSE eq. (3)) at its own leg phase psi_i = phi - rho_i:

    g_i(phi) = g_n(phi - rho_i)                                              (RiSE eq. (3))

and a behaviour changes the gait only through the offset velocities (RiSE eq. (5)):

    rho_i' = b_f,i + b_c,i                                                   (RiSE eq. (5))

Force balancing, section III. d(psi) is the desired force profile of Fig. 2: 0 in flight, a
linear attachment ramp over the ``attach`` fraction of the cycle just before psi = 0, 1 in
stance (0 <= psi < ``duty``), a linear detachment ramp over ``detach`` after it. With f_m,i the
measured fore-aft traction of foot i:

    f_i = 0 if d_i(phi) = 0 (flight), f_m,i otherwise                       (RiSE eq. (6))
    a = sum_i f_i / sum_i d_i(phi)                                           (RiSE eq. (7))
    f_d,i = d_i(phi) a                                                       (RiSE eq. (8))
    f~_i = f_i - f_d,i,   b_f,i = k_p f~_i                        (proportional)  (RiSE eqs. (9)-(10))
    b_f,i = r if f_i > t_upper f_d,i, -r if f_i < t_lower f_d,i, else 0   (deadband)  (RiSE eq. (11))

A positive rho_i' delays leg i (its foot slows down), so a foot that pulls more than its share
is slowed and one that pulls less is sped up.

Gait regulation, section IV: a fully connected network of cosines repels every offset from
every other, whose stable configurations are the 120 pentapedal gaits (offsets 1/6 apart):

    e_ij = rho_i - rho_j (mod 1)                                            (RiSE eq. (12))
    c_i(j) = cos(pi e_ij) for i != j, 0 for i = j                           (RiSE eq. (13))
    b_c,i = k_c sum_j c_i(j)                                                (RiSE eq. (14))
    b_c,i = k_c (1 - d_i(phi)) sum_j c_i(j)          (gated to flight)      (RiSE eq. (15))

The seed writes RiSE eq. (14) without a gain; k_c (1/s, ``offsets.k_c``) gives the network its time
scale, turns per second per unit of the cosine sum. ``offsets.gate`` picks RiSE eq. (14) ("always") or
RiSE eq. (15) ("flight").

The leg function g_n maps leg phase to the two joints of a RiSE leg: the crank (foot along the
wall, positive = up the wall) and the wing (foot off the wall, positive = lifted). It is a
periodic piecewise-linear path through keyframes placed by the same duty, attach and detach
fractions as d(psi), after the seed's section V-B: during attachment the foot is put flat on the
wall and pulled downward so that the spines catch (crank from c0 + pull to c0), in stance the
crank sweeps from +c0 to -c0 pulling the robot up, in detachment the foot reverses by
``unload`` to shed its load, then the wing lifts it and the crank returns in flight. The wing
presses ``press`` rad into the wall from attachment to detachment. The crank is interpolated in
sin(crank), so that the foot's position along the wall, not the crank angle, is piecewise linear
in phase and every stance foot moves at the same speed. Velocity targets are the
exact derivative (forward mode), psi_i' = phi' - rho_i'.

The feedforward gait is the same generator with r = k_p = 0: its offsets stay where they start
(the pentapod of ``offsets.rho1`` ... ``rho6``), where the network is zero.

Static (chosen by the factory): the robot's leg and joint layout. Every number is a traced
parameter ``offsets.*``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax import phase
from gaitjax.gaits.base import Gait, Targets
from gaitjax.params import ParamSpec

N_LEGS = 6
LAWS = {"deadband": 0.0, "proportional": 1.0}
GATES = {"flight": 1.0, "always": 0.0}
#: default pentapod: each leg's stance phase offset in sixths of a cycle, legs 1..6 (Fig. 1
#: numbering, 1-3 one side front to back, 4-6 the other). One leg recirculates at a time,
#: in the order 3, 5, 1, 6, 2, 4: back to front on alternating sides.
DEFAULT_SIXTHS = (2, 4, 0, 5, 1, 3)


class OffsetState(NamedTuple):
    phi: jax.Array  #: master clock (turns, [0, 1))
    rho: jax.Array  #: (6,) stance phase offsets (turns, [0, 1))
    rho_dot: jax.Array  #: (6,) last offset velocities, RiSE eq. (5) (turns/s), for inspection
    b_f: jax.Array  #: (6,) last force-balancing term (turns/s)


# ---- section III: desired forces and force balancing ----------------------------------------
def desired_force(psi, duty, attach, detach):
    """d(psi) of Fig. 2 at leg phase ``psi`` (turns, any lift): the fraction of its full load a
    foot should carry. 1 on [0, duty), ramps down over [duty, duty + detach), 0 in flight, ramps
    up over [1 - attach, 1). Broadcasts."""
    u = phase.wrap(psi)
    up = jnp.clip((u - (1.0 - attach)) / jnp.maximum(attach, 1e-6), 0.0, 1.0)
    down = jnp.clip(1.0 - (u - duty) / jnp.maximum(detach, 1e-6), 0.0, 1.0)
    return jnp.where(u < duty, 1.0, jnp.maximum(up, jnp.where(u < 1.0 - attach, down, 0.0)))


def force_in_contact(f_m, d):
    """f_i of RiSE eq. (6): the measured force, zeroed for legs in flight (d_i = 0)."""
    return jnp.where(d > 0.0, f_m, 0.0)  # RiSE eq. (6)


def average_force(f, d):
    """a of RiSE eq. (7): total force of the feet in contact over the number of feet that should be
    carrying it, a foot in attachment or detachment counting as the fraction d_i."""
    return jnp.sum(f, axis=-1) / jnp.maximum(jnp.sum(d, axis=-1), 1e-6)  # RiSE eq. (7)


def desired_forces(f, d):
    """f_d,i = d_i a, RiSE eq. (8)."""
    return d * average_force(f, d)[..., None]  # RiSE eq. (8)


def balance_proportional(f, f_d, k_p):
    """b_f,i = k_p (f_i - f_d,i), RiSE eqs. (9)-(10)."""
    return k_p * (f - f_d)  # RiSE eqs. (9)-(10)


def balance_deadband(f, f_d, t_upper, t_lower, r):
    """RiSE eq. (11): +r (delay) above t_upper f_d, -r (speed up) below t_lower f_d, 0 between."""
    return jnp.where(f > t_upper * f_d, r, jnp.where(f < t_lower * f_d, -r, 0.0))  # RiSE eq. (11)


# ---- section IV: gait regulation ------------------------------------------------------------
def coordination(rho):
    """sum_j c_i(j) of RiSE eqs. (12)-(14) for offsets ``rho`` (..., N) in turns: (..., N)."""
    e = phase.wrap(rho[..., :, None] - rho[..., None, :])  # RiSE eq. (12), in [0, 1)
    c = jnp.cos(0.5 * (2.0 * jnp.pi * e))  # RiSE eq. (13)
    n = rho.shape[-1]
    c = jnp.where(jnp.eye(n, dtype=bool), 0.0, c)  # c_i(i) = 0
    return jnp.sum(c, axis=-1)  # RiSE eq. (14)


def regulation(rho, d, k_c, gate):
    """b_c,i: RiSE eq. (14) when gate = 0, RiSE eq. (15) (only in flight, weight 1 - d_i) when gate = 1."""
    return k_c * (1.0 - gate * d) * coordination(rho)  # RiSE eqs. (14), (15)


# ---- the leg function ---------------------------------------------------------------------
def leg_keyframes(p):
    """Keyframes (psi (6,), crank (6,), wing (6,)) of g_n over one cycle, from psi = 0; the path
    is periodic (the last keyframe joins the first through the attachment)."""
    duty, att, det = p["duty"], p["attach"], p["detach"]
    c0, pull, unload = p["crank_amp"], p["pull"], p["unload"]
    press, lift = -p["press"], p["lift"]
    f0 = duty + det  # flight starts
    f1 = 1.0 - att  # flight ends: attachment starts
    fl = f1 - f0
    xs = jnp.stack([0.0 * duty, duty, f0, f0 + 0.3 * fl, f1 - 0.3 * fl, f1])
    crank = jnp.stack([c0, -c0, -c0 + unload, -c0 + unload, c0 + pull, c0 + pull])
    wing = jnp.stack([press, press, press, lift, lift, press])
    return xs, crank, wing


def leg_function(p, psi):
    """g_n(psi): (crank, wing) joint angles (rad) at leg phase ``psi`` (turns), RiSE eq. (3)'s
    normalized leg function, the same for every leg. ``psi`` (N,)."""
    xs, crank, wing = leg_keyframes(p)
    u = phase.wrap(psi)
    # the crank is interpolated in sin(crank): the foot's fore-aft position along the wall is
    # then linear in phase between keyframes, so all stance feet move at one speed
    s = jnp.interp(u, xs, jnp.sin(crank), period=1.0)
    return (jnp.arcsin(jnp.clip(s, -1.0, 1.0)), jnp.interp(u, xs, wing, period=1.0))


def _smoothstep(u):
    u = jnp.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def offsets_field(p, rho, phi, traction):
    """rho' of RiSE eq. (5) and its force-balancing part: (rho_dot (6,), b_f (6,)).

    ``traction`` (6,): measured fore-aft traction f_m,i (N, positive when the wall holds the foot
    up). Both force laws are computed and ``p["law"]`` selects one (a traced choice)."""
    d = desired_force(phi - rho, p["duty"], p["attach"], p["detach"])
    f = force_in_contact(traction, d)  # RiSE eq. (6)
    f_d = desired_forces(f, d)  # RiSE eqs. (7)-(8)
    b_dead = balance_deadband(f, f_d, p["t_upper"], p["t_lower"], p["r"])  # RiSE eq. (11)
    b_prop = balance_proportional(f, f_d, p["k_p"])  # RiSE eqs. (9)-(10)
    b_f = jnp.where(p["law"] > 0.5, b_prop, b_dead)
    b_c = regulation(rho, d, p["k_c"], p["gate"])  # RiSE eq. (15) or (14), by the gate
    return b_f + b_c, b_f  # RiSE eq. (5)


def initial_offsets(p):
    """(6,) stance phase offsets from the parameters ``rho1`` ... ``rho6`` (turns)."""
    return phase.wrap(jnp.stack([jnp.asarray(p[f"rho{i + 1}"]) for i in range(N_LEGS)]))


def offset_params(name: str = "offsets") -> tuple[ParamSpec, ...]:
    P = ParamSpec
    specs = [
        P(f"{name}.freq", 0.8, "Hz", 0.0, 10.0, "master clock rate phi' (cycles per second)"),
        P(f"{name}.duty", 0.72, "1", 0.05, 0.95, "stance: fraction of the cycle at full desired load, Fig. 2"),
        P(f"{name}.attach", 0.06, "1", 0.01, 0.3, "attachment ramp before stance, Fig. 2 (cycle fraction)"),
        P(f"{name}.detach", 0.06, "1", 0.01, 0.3, "detachment ramp after stance, Fig. 2 (cycle fraction)"),
        P(f"{name}.law", "deadband", "1", doc="force-balancing law: deadband RiSE eq. (11) or proportional RiSE eqs. (9)-(10)",
          choices=LAWS),
        P(f"{name}.r", 0.0, "turn/s", 0.0, 5.0, "rate of the deadband law, RiSE eq. (11) (0: feedforward)"),
        P(f"{name}.t_upper", 1.25, "1", 1.0, 10.0, "upper deadband threshold t_upper, RiSE eq. (11)"),
        P(f"{name}.t_lower", 0.75, "1", 0.0, 1.0, "lower deadband threshold t_lower, RiSE eq. (11)"),
        P(f"{name}.k_p", 0.0, "turn/(N s)", 0.0, 10.0, "gain of the proportional law, RiSE eq. (10)"),
        P(f"{name}.k_c", 0.0, "turn/s", 0.0, 50.0, "gain of the cosine network, RiSE eqs. (14)-(15)"),
        P(f"{name}.gate", "flight", "1", doc="regulate only in flight, RiSE eq. (15), or always, RiSE eq. (14)",
          choices=GATES),
        P(f"{name}.crank_amp", 0.35, "rad", 0.0, 1.2, "crank sweep half-amplitude c0 of the stance stroke"),
        P(f"{name}.pull", 0.06, "rad", 0.0, 0.5, "downward crank pull during attachment"),
        P(f"{name}.unload", 0.06, "rad", 0.0, 0.5, "crank reversal during detachment"),
        P(f"{name}.lift", 0.35, "rad", 0.0, 1.2, "wing lift in flight"),
        P(f"{name}.press", 0.05, "rad", 0.0, 0.3, "wing press into the wall from attachment to detachment"),
        P(f"{name}.ramp", 0.0, "s", 0.0, 10.0,
          "start-up blend from the standing pose into the gait (0: start in the gait's pose)"),
    ]
    for i, k in enumerate(DEFAULT_SIXTHS):
        specs.append(P(f"{name}.rho{i + 1}", round(k / 6.0, 6), "turn", 0.0, 1.0,
                       f"initial stance phase offset rho_{i + 1} of leg {i + 1}"))
    return tuple(specs)


def offsets(robot) -> Gait:
    """The master-clock + stance-phase-offset generator for a robot with RiSE's six two-joint
    legs (actuated joints ``<leg>_crank`` and ``<leg>_wing`` for legs in ``robot.legs``).

    Force balancing reads ``obs.sensors["traction"]`` (6,), the fore-aft traction of each foot
    (N), which the RiSE robot senses (:meth:`gaitjax.robots.rise.Climber.sense`); a robot that
    does not sense it runs the gait with the feedback off.
    """
    legs = tuple(robot.legs)
    if len(legs) != N_LEGS:
        raise ValueError(f"the offsets gait needs six legs, the robot has {len(legs)}")
    joints = tuple(robot.actuator_joints)
    try:
        crank_idx = np.array([joints.index(f"{leg}_crank") for leg in legs])
        wing_idx = np.array([joints.index(f"{leg}_wing") for leg in legs])
    except ValueError:
        raise ValueError("the offsets gait needs actuated joints <leg>_crank and <leg>_wing") from None
    nu = len(joints)

    def init(p, key):
        del key
        rho = initial_offsets(p)
        z = jnp.zeros_like(rho)
        return OffsetState(jnp.zeros_like(rho[0]), rho, z, z)

    def step(p, state: OffsetState, obs, dt):
        traction = obs.sensors.get("traction")
        if traction is None:  # static: no force sensing, no force balancing
            traction = jnp.zeros_like(state.rho)
        rho_dot, b_f = offsets_field(p, state.rho, state.phi, traction)  # RiSE eq. (5)
        rho = phase.wrap(state.rho + dt * rho_dot)
        phi = phase.wrap(state.phi + dt * p["freq"])
        psi_dot = p["freq"] - rho_dot
        # RiSE eq. (3): g_i(phi) = g_n(phi - rho_i), and its velocity by forward mode
        (crank, wing), (dcrank, dwing) = jax.jvp(lambda s: leg_function(p, s), (phi - rho,), (psi_dot,))
        r = jnp.maximum(p["ramp"], 1e-6)
        alpha = jnp.where(p["ramp"] > 0, _smoothstep(obs.t / r), 1.0)  # ramp 0: in the gait at once
        dalpha = jnp.where((obs.t > 0) & (obs.t < r), 6.0 * (obs.t / r) * (1 - obs.t / r) / r, 0.0)
        s_c, s_w = jnp.zeros_like(crank), jnp.full_like(wing, -1.0) * p["press"]
        q = jnp.zeros((nu,), crank.dtype).at[crank_idx].set(s_c + alpha * (crank - s_c))
        q = q.at[wing_idx].set(s_w + alpha * (wing - s_w))
        qd = jnp.zeros((nu,), crank.dtype).at[crank_idx].set(alpha * dcrank + dalpha * (crank - s_c))
        qd = qd.at[wing_idx].set(alpha * dwing + dalpha * (wing - s_w))
        return OffsetState(phi, rho, rho_dot, b_f), Targets(q, qd)

    return Gait("offsets", offset_params(), init, step)


# ---- physics-free gait regulation (Figs. 5, 6) ---------------------------------------------
def simulate_regulation(rho0, *, k_c, duration, dt=0.01, gate=0.0, freq=1.0,
                        duty=0.72, attach=0.06, detach=0.06):
    """Offsets under the cosine network alone (no forces, b_f = 0) from ``rho0`` (6,), turns.

    gate = 0: RiSE eq. (14), as in Fig. 5; gate = 1: RiSE eq. (15), coordinated only in flight while the
    master clock runs at ``freq``, as in Fig. 6. Returns the final offsets (6,). Vmap it over
    many starts. ``duration`` and ``dt`` are static.
    """
    n = int(round(duration / dt))

    def body(carry, _):
        phi, rho = carry
        d = desired_force(phi - rho, duty, attach, detach)
        rho = phase.wrap(rho + dt * regulation(rho, d, k_c, gate))  # RiSE eq. (5) with b_f = 0
        return (phase.wrap(phi + dt * freq), rho), None

    rho0 = jnp.asarray(rho0)
    (_, rho), _ = jax.lax.scan(body, (jnp.zeros_like(rho0[0]), rho0), None, length=n)
    return rho


def pentapod_error(rho):
    """Largest deviation (turns) of the gaps between cyclically consecutive offsets from 1/6:
    0 for a pentapedal gait. ``rho`` (..., 6)."""
    s = jnp.sort(phase.wrap(rho), axis=-1)
    gaps = jnp.diff(jnp.concatenate([s, s[..., :1] + 1.0], axis=-1), axis=-1)
    return jnp.max(jnp.abs(gaps - 1.0 / rho.shape[-1]), axis=-1)


def leg_order(rho) -> tuple[int, ...]:
    """The pentapod's leg order: legs (1-based) by stance phase offset, starting at leg 1."""
    rho = np.asarray(rho, dtype=np.float64)
    rel = (rho - rho[0]) % 1.0
    return tuple(int(i) + 1 for i in np.argsort(rel, kind="stable"))


__all__ = ["GATES", "LAWS", "OffsetState", "average_force", "balance_deadband", "balance_proportional",
           "coordination", "desired_force", "desired_forces", "force_in_contact", "leg_function",
           "leg_order", "offset_params", "offsets", "offsets_field", "pentapod_error", "regulation", "simulate_regulation"]
