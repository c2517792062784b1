"""The Klavins clock with a PLH deformation and leg feedback (RHex seed, section II).

The gait generator's state is the clock s in C = T^k (turns); here k = 2 virtual legs (Fig. 4).
Per control tick of length dt:

    kappa(s, theta) = -sin(2 pi (s - h^-1(theta)))                       (RHex eq. (4))
    s' = W + k_cd grad Psi(s) + k_ff kappa(s, theta),   W = omega A,     (RHex eq. (2))
         Psi(s) = sum_{i<j} cos(2 pi (A_i s_j - A_j s_i))
    phi = h(s)                                                           (RHex eq. (3))

integrated by explicit Euler, and each physical leg tracks its virtual leg's phi with the joint
PD of RHex eq. (1) (``servo.kp``, ``servo.kd``; the servo applies torques, theta'' follows through
the leg's inertia). theta is the virtual leg angle: the average of its legs' angles (footnote 5,
:func:`gaitjax.phase.cmean`). The PD error is circular: each leg's target is the lift of phi
nearest its own angle, so a leg that recirculates never unwinds. The target's velocity is
phi' = Dh(s) s' (forward mode through h).

With k_ff = 0 the clock ignores the legs: s converges to the template cycle (the line through
the origin along A, where Psi is largest) at a rate set by k_cd, and stays on it whatever the
legs do: pure feedforward, the seed's original RHex controller (k_cd -> infinity is the
centralised limit). k_ff > 0 lets the legs pull their clocks (feedback); k_cd > 0 couples the
clocks to each other (centralisation). (k_ff, k_cd) is the coordination plane of Fig. 6.

h = h_pl is a PLH built by :func:`gaitjax.plh.virtual_biped`: vertices at clock positions
u_0 = 0 < u_1 < ... on the template map to the gait's virtual leg angles (a_i, b_i) (radians,
``clock.a<i>``, ``clock.b<i>``, each a scalar parameter so that an optimiser can name it), and
the generated gait is the polygon through them. A PLH that these parameters tangle cannot be
refused inside a batched rollout: the state's ``valid`` flag is false and the rollout is
flagged invalid (inf cost); :func:`check_params` refuses it on the host.

At the start the legs stand straight down (angle 0); the command blends from there into phi
over ``clock.ramp`` seconds (smoothstep of a continuously lifted phi), so no target jumps.

Leg groupings (virtual legs, Fig. 4), RHex legs FL ML RL (left) FR MR RR (right):

- ``tripod``: (FL, MR, RL) and (FR, ML, RR), the alternating tripods, rotation vector (1, 1);
- ``hill-climbing``: (FL, FR, ML, MR) and (RL, RR): front and middle pairs, and the rear pair
  that carries most of the weight (our reading of Fig. 4 middle; the text names no legs);
- ``hill-traversal``: (FR, MR, RR) downhill and (FL, ML, RL) uphill, for a slope rising to the
  left (``terrain.traverse``); the uphill virtual leg does not recirculate, so the generated
  gait has rotation vector (1, 0), and so has the model gait (A = (1, 0)).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax import phase, plh
from gaitjax.gaits.base import Gait, Obs, Targets
from gaitjax.params import ParamSpec

TWO_PI = 2.0 * math.pi

GROUPINGS = {
    "tripod": (("FL", "MR", "RL"), ("FR", "ML", "RR")),
    "hill-climbing": (("FL", "FR", "ML", "MR"), ("RL", "RR")),
    "hill-traversal": (("FR", "MR", "RR"), ("FL", "ML", "RL")),
}
ROTATION = {"tripod": (1, 1), "hill-climbing": (1, 1), "hill-traversal": (1, 0)}


def buehler_clock(duty: float = 0.6, sweep: float = 1.0, offset: float = 0.0):
    """The hand-tuned RHex walking clock (Fig. 2) as PLH vertices, for two tripods half a cycle
    apart: each leg sweeps ``sweep`` rad through stance (centred on ``offset``, 0 = straight down)
    in ``duty`` of the cycle and recirculates in the rest.

    Returns (u (4,) clock positions, a (4,), b (4,) rad) at the four events: tripod 1 touches
    down (u = 0), tripod 2 lifts off (duty - 1/2), tripod 2 touches down (1/2), tripod 1 lifts
    off (duty). Needs 1/2 < duty < 1.
    """
    d, ps, o = duty, sweep, offset

    def stance(frac):  # angle a fraction of the way through stance
        return o - ps / 2 + ps * frac / d

    u = np.array([0.0, d - 0.5, 0.5, d])
    a = np.array([stance(0.0), stance(d - 0.5), stance(0.5), stance(d)])
    b = np.array([stance(0.5), stance(d), stance(0.0) + TWO_PI, stance(d - 0.5) + TWO_PI])
    return u, a, b


def _traversal_defaults():
    u, a, _ = buehler_clock()
    b = np.array([0.35, 0.35, -0.35, -0.35])  # uphill legs paddle back and forth, never over the top
    return u, a, b


class ClockState(NamedTuple):
    s: jax.Array  #: (2,) clock, turns, in [0, 1)
    phi_lift: jax.Array  #: (2,) phi = h(s), turns, lifted continuously (for the start-up blend)
    valid: jax.Array  #: the PLH is not tangled (bool)


def psi(s, A):
    """Psi(s) = sum_{i<j} cos(2 pi (A_i s_j - A_j s_i)), RHex eq. (2)'s coordination potential."""
    k = s.shape[-1]
    return sum(jnp.cos(TWO_PI * (A[i] * s[j] - A[j] * s[i])) for i in range(k) for j in range(i + 1, k))


def clock_field(s, theta_c, *, A, omega, k_cd, k_ff):
    """s' of RHex eq. (2), with theta_c = h^-1(theta) the legs' clock-space phase, RHex eq. (4)."""
    A_ = jnp.asarray(A, s.dtype)
    kappa = -jnp.sin(TWO_PI * (s - theta_c))  # RHex eq. (4)
    return omega * A_ + k_cd * jax.grad(psi)(s, A) + k_ff * kappa  # RHex eq. (2)


def _smoothstep(x):
    x = jnp.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def clock(robot, grouping: str = "tripod", n_vertices: int = 4, sub: int = 5) -> Gait:
    """The clock gait generator for a robot with RHex's six legs.

    Static: ``grouping`` (the virtual legs and the rotation vector), the number of PLH vertices
    on the gait and their subdivision. Everything else is a traced parameter ``clock.*``.
    """
    if grouping not in GROUPINGS:
        raise ValueError(f"unknown leg grouping {grouping!r} (valid: {', '.join(GROUPINGS)})")
    legs = tuple(robot.legs)
    groups = GROUPINGS[grouping]
    missing = sorted({leg for g in groups for leg in g} - set(legs))
    if missing:
        raise ValueError(f"the clock gait needs legs {sorted({x for g in groups for x in g})}, "
                         f"the robot lacks {missing}")
    idx = [np.array([legs.index(x) for x in g]) for g in groups]
    leg_group = np.zeros(len(legs), dtype=np.int64)
    for gi, ii in enumerate(idx):
        leg_group[ii] = gi
    A = ROTATION[grouping]
    B = A  # the generated gait winds like the model gait
    if n_vertices != 4:
        raise ValueError("the default gaits have 4 PLH vertices")
    u0, a0, b0 = _traversal_defaults() if grouping == "hill-traversal" else buehler_clock()
    name = "clock"
    params = [
        ParamSpec(f"{name}.omega", 1.5, "Hz", 0.0, 10.0, "clock speed omega: cycles per second, RHex eq. (2)"),
        ParamSpec(f"{name}.k_cd", 2.0, "1/s", 0.0, 20.0,
                  "centralisation gain k_cd of the coordination potential, RHex eq. (2)"),
        ParamSpec(f"{name}.k_ff", 0.0, "1/s", 0.0, 20.0, "leg feedback gain k_ff, RHex eqs. (2), (4)"),
        ParamSpec(f"{name}.ramp", 0.5, "s", 0.0, 10.0, "start-up blend from standing into the gait"),
        ParamSpec(f"{name}.dphase0", 0.0, "turn", -0.5, 0.5,
                  "initial offset of clock 2 from the template cycle (0: start on it)"),
    ]
    for i in range(1, n_vertices):
        params.append(ParamSpec(f"{name}.u{i}", round(float(u0[i]), 6), "turn", 0.0, 1.0,
                                f"clock position of PLH vertex {i} on the model gait (u0 = 0)"))
    for i in range(n_vertices):
        params.append(ParamSpec(f"{name}.a{i}", round(float(a0[i]), 6), "rad", -3 * math.pi, 5 * math.pi,
                                f"virtual leg 1 ({' '.join(groups[0])}) angle at PLH vertex {i} (0 = down)"))
    for i in range(n_vertices):
        params.append(ParamSpec(f"{name}.b{i}", round(float(b0[i]), 6), "rad", -3 * math.pi, 5 * math.pi,
                                f"virtual leg 2 ({' '.join(groups[1])}) angle at PLH vertex {i} (0 = down)"))
    make_plh = functools.partial(gait_plh, n_vertices=n_vertices, A=A, B=B, sub=sub)

    def virtual_angles(q):
        """theta: each virtual leg's average angle, turns (footnote 5)."""
        return jnp.stack([phase.cmean(phase.to_turns(q[ii])) for ii in idx])

    def init(p, key):
        del key
        h = make_plh(p)
        dphase = jnp.asarray(p["dphase0"])
        s0 = phase.wrap(jnp.stack([jnp.zeros_like(dphase), dphase]))
        phi0 = plh.apply(h, s0)
        phi0 = phase.lift(phi0, jnp.zeros_like(phi0))  # standing legs point down: angle 0
        return ClockState(s0, phi0, plh.orientation_ok(h))

    def step(p, state: ClockState, obs: Obs, dt):
        h = make_plh(p)
        theta = virtual_angles(obs.q)
        theta_c = plh.apply_inverse(h, phase.wrap(theta))  # RHex eq. (4)'s h^-1(theta)
        sdot = clock_field(state.s, theta_c, A=A, omega=p["omega"], k_cd=p["k_cd"], k_ff=p["k_ff"])
        s = phase.wrap(state.s + dt * sdot)
        phi, phidot = jax.jvp(lambda z: plh.apply(h, z), (s,), (sdot,))  # RHex eq. (3), turns and turns/s
        phi_lift = phase.lift(phi, state.phi_lift + dt * phidot)
        r = jnp.maximum(p["ramp"], 1e-6)
        alpha = _smoothstep(obs.t / r)
        dalpha = jnp.where((obs.t > 0) & (obs.t < r), 6.0 * (obs.t / r) * (1 - obs.t / r) / r, 0.0)
        cmd = alpha * phi_lift  # blend from the standing angle 0 into the gait
        cmd_dot = alpha * phidot + dalpha * phi_lift
        # RHex eq. (1): each leg tracks its virtual leg, the error taken on the circle
        q_t = phase.to_turns(obs.q)
        tgt = q_t + phase.cdiff(cmd[leg_group], q_t)
        return (ClockState(s, phi_lift, state.valid),
                Targets(phase.to_rad(tgt), phase.to_rad(cmd_dot[leg_group])))

    gait = Gait(name, tuple(params), init, step, valid=lambda state: state.valid)
    check_params(gait, {}, grouping=grouping)  # the defaults must make a valid PLH
    return gait


def gait_plh(p, *, n_vertices: int, A, B, sub: int) -> plh.PLH:
    """The PLH of the clock parameters ``p`` ({leaf: scalar}): vertices (u_i A) -> (a_i, b_i)."""
    u = jnp.stack([jnp.zeros_like(jnp.asarray(p["a0"]))] + [jnp.asarray(p[f"u{i}"]) for i in range(1, n_vertices)])
    a = jnp.stack([jnp.asarray(p[f"a{i}"]) for i in range(n_vertices)])
    b = jnp.stack([jnp.asarray(p[f"b{i}"]) for i in range(n_vertices)])
    g = jnp.stack([a, b], axis=-1) / TWO_PI
    return plh.virtual_biped(u, g, A=A, B=B, sub=sub)


def check_params(gait: Gait, values: dict, grouping: str = "tripod", sub: int = 5) -> None:
    """Refuse, on the host, clock parameter values (dotted or leaf names; defaults fill the
    rest) whose PLH is not a homeomorphism: a :class:`~gaitjax.errors.UserError` naming the
    simplex."""
    full = {s.leaf: s.default_number for s in gait.params}
    full.update({k.split(".", 1)[-1]: float(v) for k, v in values.items()})
    n = sum(1 for k in full if k.startswith("a") and k[1:].isdigit())
    A = ROTATION[grouping]
    h = gait_plh({k: np.float64(v) for k, v in full.items()}, n_vertices=n, A=A, B=A, sub=sub)
    h = h._replace(P=np.asarray(h.P), Q=np.asarray(h.Q))
    plh.check(h, name=f"clock PLH ({grouping})")


clock_tripod = functools.partial(clock, grouping="tripod")
clock_climb = functools.partial(clock, grouping="hill-climbing")
clock_traverse = functools.partial(clock, grouping="hill-traversal")
