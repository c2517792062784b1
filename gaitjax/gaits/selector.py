"""The Sensor-Based Gait Generation system of the biped seed (Fig. 1): gait selector (Fig. 6),
interpolator and transitions, as one pure gait generator ``sbg``.

The **interpolator** walks step by step. A step is run by one module of the gait library
(:mod:`gaitjax.gaits.modules`), which gives the CoM and swing-foot references; the waist
follows from the multi-link CoM model and the joints from the leg IK. At a step's end the
swing foot has landed; it becomes the stance foot and the other foot swings next.

The **gait selector** (Fig. 6, section 5.3) decides every two steps, at the start of the walk
cycle (section 6.1), from sensor values averaged over the preceding 80 ms (section 5.3):
``z`` the ZMP's offset along the walk from the loaded soles' centre and ``H`` the angular
momentum about the CoM (right-pointing axis, :mod:`gaitjax.robots.biped` (B7)-(B8)):

    z outside [gamma_min, gamma_max]            -> defensive fall
    z outside [alpha_min, alpha_max]            -> static walk
    z inside, H inside [beta_min, beta_max]     -> multi-linked inverted pendulum
    z inside, H outside                         -> multi-phase gait                  (Fig. 6, biped eq. (14))

``sbg.mode`` chooses the selector (``selector``) or one fixed module for the whole walk (the
single-gait rows of Tables 1 and 3), so every experiment is one compiled rollout.

A change of gait is made by the **transition module** (:mod:`gaitjax.gaits.transition`) in
place of the new module's double support: over ``sbg.t_tr`` seconds (0.40 s, section 5.4)
with both feet planted, the CoM moves from the old gait's state to the new module's state at
the start of its single support, by algorithm 1 (cubic, biped eqs. (5)-(7)) or algorithm 2 (spline,
biped eq. (13)). The walk starts from standing the same way. The defensive fall lowers the CoM over
the middle of the feet and stops; after ``sbg.steps`` steps the robot stops the same way at
full height. The first step from standing is a static-walk step for every mode (a pendulum gait cannot
start from rest in one step); ``sbg.initial`` is the module of the rest of the first cycle,
before the first selection, and in a fixed mode the module walks every step after the first.

Thresholds (metres and kg m^2/s). gamma is biped eq. (14)'s: +-40 mm, the sole's toe and heel. The
seed's alpha band is 16 mm wide (20 % of the 80 mm sole) and shifted by its robot's own offset
(Mk.3's CoG projection, +2 mm); ours keeps the width and is centred on this robot's offset, the
averaged ZMP that all three modules show at the selection instant on even ground, -17 mm (the
landing of the swing foot falls in the 80 ms window and loads its heel first): alpha = -25 to
-9 mm. The seed's beta (-0.15 to -0.030) was set from preliminary runs on Mk.3 (its gear
backlash), so ours was set the same way, from single-gait runs of this model on even ground
(``gaitjax.studies.biped``, the ``calibrate`` experiment): the multi-phase and pendulum gaits
show -0.012 and -0.019 kg m^2/s there, the static walk about 0, so beta = -0.025 to -0.008 (a
forward-rotating walk, the sign of the seed's band).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax.gaits.base import Gait, Targets
from gaitjax.gaits.modules import (FALL, MLIP, MPG, STATIC, STOP, Footing, module_com, module_params, stride,
                                   swing_foot, timing)
from gaitjax.gaits.transition import cubic, spline3, stabilise, support_box
from gaitjax.params import ParamSpec
from gaitjax.protocol import HumanoidLegs

#: sensor averaging window before a selection (s), section 5.3
AVG_WINDOW = 0.080
#: the selection is made every this many steps, at the start of the walk cycle (section 6.1)
SELECT_EVERY = 2
MODES = {"selector": -1.0, "static": 0.0, "mpg": 1.0, "mlip": 2.0}
INITIAL = {"static": 0.0, "mpg": 1.0, "mlip": 2.0}
TRANSITIONS = {"alg1": 1.0, "alg2": 2.0}


def select(z, H, p):
    """The gait selector of Fig. 6 with the thresholds of biped eq. (14) (``p``: alpha, beta,
    gamma bands) on averaged sensor values: ZMP offset ``z`` (m) and angular momentum ``H``
    (kg m^2/s), scalars; returns the module index (int32)."""
    z, H = jnp.asarray(z), jnp.asarray(H)  # arrays: `~` of a Python bool is bitwise (~True == -2)
    in_gamma = (z >= p["gamma_min"]) & (z <= p["gamma_max"])
    in_alpha = (z >= p["alpha_min"]) & (z <= p["alpha_max"])
    in_beta = (H >= p["beta_min"]) & (H <= p["beta_max"])
    g = jnp.where(~in_gamma, FALL, jnp.where(~in_alpha, STATIC, jnp.where(in_beta, MLIP, MPG)))
    return g.astype(jnp.int32)


class SBGState(NamedTuple):
    t0: jax.Array  #: start time of the current step (s)
    k: jax.Array  #: steps completed (int32)
    g: jax.Array  #: module of the current step (int32; FALL, STOP rest)
    trans: jax.Array  #: bool: the step begins with a transition
    side: jax.Array  #: int32: 1 when the left foot stands (the right swings), 0 otherwise
    rear: jax.Array  #: (2,) swing foot at the step's start
    stance: jax.Array  #: (2,)
    land: jax.Array  #: (2,)
    c0: jax.Array  #: (3,) CoM reference at the step's start
    v0: jax.Array
    a0: jax.Array
    com: jax.Array  #: (3,) CoM reference at the last tick
    vel: jax.Array
    acc: jax.Array
    buf: jax.Array  #: (n, 2) last n samples of (z, H) for the 80 ms average
    bi: jax.Array  #: ring index
    avg: jax.Array  #: (2,) averages used at the last selection
    selected: jax.Array  #: bool: a selection was made at this tick
    t_done: jax.Array  #: time the commanded steps were completed (inf before)
    defensive: jax.Array  #: bool: the defensive fall was selected
    n_gait: jax.Array  #: (3,) steps walked by each module
    n_trans: jax.Array  #: transitions made (gait changes after the start)
    waist: jax.Array  #: (3,) waist reference at the last tick (the reference pose's base)
    wvel: jax.Array  #: (3,) its velocity
    stab_x: jax.Array  #: (2,) the Fig. 4 stabiliser's single-mass CoM (algorithm 2), xy
    stab_v: jax.Array  #: (2,) its velocity
    n_clip: jax.Array  #: ticks at which the stabiliser held its ZMP on the support polygon's edge
    ticks: jax.Array  #: int32: control ticks since the current step began (its clock: tau = ticks dt)


def sbg_params() -> tuple[ParamSpec, ...]:
    P = "sbg"
    return module_params(P) + (
        ParamSpec(f"{P}.mode", "selector", "1", doc="the gait selector, or one module for the whole walk",
                  choices=MODES),
        ParamSpec(f"{P}.initial", "mpg", "1", doc="module of the first walk cycle", choices=INITIAL),
        ParamSpec(f"{P}.steps", 10.0, "1", 1.0, 200.0, "commanded steps (the seed: 10)"),
        ParamSpec(f"{P}.transition", "alg1", "1", doc="transition algorithm 1 (cubic) or 2 (spline)",
                  choices=TRANSITIONS),
        ParamSpec(f"{P}.t_tr", 0.40, "s", 0.05, 2.0, "transition period (section 5.4: 0.40 s)"),
        ParamSpec(f"{P}.spline_a0", 1.0, "1", 0.0, 1.0,
                  "algorithm 2's spline: 1 matches the old gait's acceleration at the transition's start "
                  "(biped eq. (13)); 0 starts it at zero acceleration (an ablation)"),
        ParamSpec(f"{P}.spline_a1", 1.0, "1", 0.0, 1.0,
                  "algorithm 2's spline: 1 matches the new gait's acceleration at the transition's end "
                  "(biped eq. (13)); 0 ends it at zero acceleration (an ablation)"),
        ParamSpec(f"{P}.stabiliser", 1.0, "1", 0.0, 1.0,
                  "algorithm 2's step 2, the Fig. 4 stabiliser: 1 on, 0 off (the spline alone)"),
        ParamSpec(f"{P}.stab_through", 0.0, "1", 0.0, 1.0,
                  "algorithm 2's stabiliser: 0 over the transition only (Fig. 4); 1 on through the rest of "
                  "that step, its polygon the stance sole once the swing foot lifts"),
        ParamSpec(f"{P}.stab_kp", 100.0, "1/s^2", 0.0, 1e4,
                  "algorithm 2's stabiliser (Fig. 4): stiffness of the CoM's return to the spline, (L8)"),
        ParamSpec(f"{P}.stab_kd", 20.0, "1/s", 0.0, 1e3,
                  "algorithm 2's stabiliser (Fig. 4): damping of the CoM's return to the spline, (L8)"),
        ParamSpec(f"{P}.stab_margin", 0.010, "m", 0.0, 0.02,
                  "algorithm 2's stabiliser: its ZMP stays this far inside the support polygon, (L8)"),
        ParamSpec(f"{P}.t_start", 0.80, "s", 0.05, 5.0, "transition from standing into the first step"),
        ParamSpec(f"{P}.zmp_inset", 0.010, "m", 0.0, 0.03,
                  "the modules' lateral ZMP (and the static walk's CoM) this far inside each sole's centre"),
        ParamSpec(f"{P}.sink", 0.003, "m", 0.0, 0.02,
                  "soles aimed this far below the floor, so that a swing foot lands under the stance leg's sag"),
        ParamSpec(f"{P}.fall_com", 0.15, "m", 0.10, 0.21, "CoM height of the defensive fall"),
        ParamSpec(f"{P}.alpha_min", -0.025, "m", -0.1, 0.1,
                  "ZMP band for dynamic gaits, biped eq. (14): 16 mm wide, centred on this robot's offset"),
        ParamSpec(f"{P}.alpha_max", -0.009, "m", -0.1, 0.1,
                  "ZMP band for dynamic gaits, biped eq. (14): 16 mm wide, centred on this robot's offset"),
        ParamSpec(f"{P}.beta_min", -0.025, "kg m^2/s", -10.0, 10.0,
                  "angular-momentum band for the pendulum gait, biped eq. (14) (calibrated to this model)"),
        ParamSpec(f"{P}.beta_max", -0.008, "kg m^2/s", -10.0, 10.0,
                  "angular-momentum band for the pendulum gait, biped eq. (14) (calibrated to this model)"),
        ParamSpec(f"{P}.gamma_min", -0.040, "m", -0.2, 0.2, "ZMP limit of stability (heel), biped eq. (14)"),
        ParamSpec(f"{P}.gamma_max", 0.040, "m", -0.2, 0.2, "ZMP limit of stability (toe), biped eq. (14)"),
    )


def sbg(robot, dt: float = None) -> Gait:
    """The Sensor-Based Gait Generation system for a biped with humanoid legs (the robot is a
    :class:`~gaitjax.protocol.HumanoidLegs`: its leg IK, multi-link CoM model and dimensions).
    ``dt`` (static) sizes the 80 ms averaging buffer; by default the robot model's time step.

    The selector reads ``obs.sensors["zmp_dev"]`` and ``obs.sensors["angmom"]`` (the robot senses
    them: :meth:`gaitjax.robots.biped.Biped.sense`)."""
    if not isinstance(robot, HumanoidLegs):
        raise ValueError("the sensor-based gait generator needs a biped with humanoid legs")
    dt = float(robot.mj_model.opt.timestep) if dt is None else float(dt)
    n_avg = max(1, int(round(AVG_WINDOW / dt)))
    params = sbg_params()
    w = robot.hip_y
    ankle_h, stand_h = robot.ankle_height, robot.stand_height
    com_model, legs_ik, waist_for_com = robot.com_model, robot.legs_ik, robot.waist_for_com
    half_sole = 0.5 * np.asarray(getattr(robot, "sole_size", (0.080, 0.050)), np.float32)  # (L8)

    def init(p, key):
        del key
        f32 = jnp.float32
        ank = jnp.array([[0.0, -w, ankle_h], [0.0, w, ankle_h]], f32)
        c = com_model(jnp.array([0.0, 0.0, stand_h], f32), ank)
        g = jnp.int32(STATIC)  # the first step, from standing, is a static one for every gait
        stance = jnp.array([0.0, w], f32)
        rear = jnp.array([0.0, -w], f32)
        land = jnp.stack([stance[0] + stride(p, g), rear[1]])
        z3 = jnp.zeros(3, f32)
        return SBGState(t0=f32(0.0), k=jnp.int32(0), g=g, trans=jnp.array(True), side=jnp.int32(1),
                        rear=rear, stance=stance, land=land, c0=c, v0=z3, a0=z3, com=c, vel=z3, acc=z3,
                        buf=jnp.zeros((n_avg, 2), f32), bi=jnp.int32(0), avg=jnp.zeros(2, f32),
                        selected=jnp.array(False), t_done=f32(jnp.inf), defensive=jnp.array(False),
                        n_gait=jnp.zeros(3, jnp.int32), n_trans=jnp.int32(0),
                        waist=jnp.array([0.0, 0.0, stand_h], f32), wvel=z3, stab_x=c[:2], stab_v=z3[:2],
                        n_clip=jnp.int32(0), ticks=jnp.int32(-1))

    def reference(p, s: SBGState, tau):
        """(joint targets (12,), CoM (3,), waist (3,), ankles (2, 3)) at time tau of the current
        step."""
        p = {**p, "pivot_z": p["mlip_pivot"]}  # the pendulum's pivot above the floor, (L6)
        g = s.g
        walking = g < FALL
        td, ts = timing(p, g)
        t_tr = jnp.where(s.k == 0, p["t_start"], p["t_tr"])
        tau_m = jnp.where(s.trans, tau - t_tr + td, tau)  # the module's own clock
        tau_m = jnp.where(tau_m < 0, 0.0, jnp.where(tau_m > td + ts, td + ts, tau_m))
        # the module plans on the steady footing of its own stride (virtual rear foot, see gaitjax.gaits.modules)
        # and with its lateral ZMP ``zmp_inset`` inside each sole's centre, toward the midline
        sgn = jnp.sign(s.stance[1] - s.rear[1])
        st_v = s.stance - jnp.stack([0.0, sgn * p["zmp_inset"]])
        virt = Footing(st_v - jnp.stack([stride(p, g), st_v[1] - (s.rear[1] + sgn * p["zmp_inset"])]), st_v, s.land)
        com_m = module_com(p, g, tau_m, virt)
        # the new module's state at the start of its single support, for the transition
        f_e = lambda t: module_com(p, g, t, virt)  # noqa: E731
        ce, ve = jax.jvp(f_e, (td,), (jnp.ones_like(td),))
        ae = jax.jvp(lambda t: jax.jvp(f_e, (t,), (jnp.ones_like(t),))[1], (td,), (jnp.ones_like(td),))[1]
        alg2 = p["transition"] > 1.5
        spl = spline3(s.c0, s.v0, s.a0 * p["spline_a0"], ce, ve, ae * p["spline_a1"], tau, t_tr)
        c_tr = jnp.where(alg2, spl, cubic(s.c0, s.v0, ce, ve, tau, t_tr))
        in_tr = s.trans & (tau < t_tr)
        # resting (defensive fall, stop): to the middle of the feet, lowered for the fall
        mid = 0.5 * (s.rear + s.stance)
        h_rest = jnp.where(g == FALL, p["fall_com"], p["com_height"])
        c_rest = cubic(s.c0, s.v0, jnp.concatenate([mid, h_rest[None]]), jnp.zeros(3), tau, p["t_tr"])
        com = jnp.where(walking, jnp.where(in_tr, c_tr, com_m), c_rest)
        # feet
        u = (tau_m - td) / jnp.maximum(ts, 1e-6)
        sink = jnp.stack([0.0, 0.0, p["sink"]]).astype(com.dtype)
        rear3 = jnp.concatenate([s.rear, jnp.full((1,), ankle_h, com.dtype)])
        sw = jnp.where(walking & ~in_tr & (tau_m >= td), swing_foot(p, u, Footing(s.rear, s.stance, s.land), ankle_h), rear3)
        st = jnp.concatenate([s.stance, jnp.full((1,), ankle_h, com.dtype)])
        sw, st = sw - sink, st - sink  # both soles aimed ``sink`` below the floor: the legs' sag
        ankles = jnp.where(s.side == 1, jnp.stack([sw, st]), jnp.stack([st, sw]))  # (R, L)
        waist = waist_for_com(com, ankles)
        return legs_ik(waist, ankles), com, waist, ankles

    def joints(com, ankles):
        """(joint targets, waist) that put the multi-link CoM at ``com`` over planted ``ankles``."""
        waist = waist_for_com(com, ankles)
        return legs_ik(waist, ankles), waist

    def step_duration(p, s):
        td, ts = timing(p, s.g)
        t_tr = jnp.where(s.k == 0, p["t_start"], p["t_tr"])
        d = jnp.where(s.trans, t_tr, td) + ts
        return jnp.where(s.g < FALL, d, jnp.inf)

    def step(p, s: SBGState, obs, dt_):
        t = obs.t
        # sensors into the 80 ms ring buffer
        buf = s.buf.at[s.bi].set(jnp.stack([obs.sensors["zmp_dev"][0], obs.sensors["angmom"]]).astype(s.buf.dtype))
        s = s._replace(buf=buf, bi=(s.bi + 1) % n_avg, selected=jnp.array(False))
        # step boundary: the swing foot has landed. The step's clock counts its ticks (tau = ticks
        # dt), and the boundary is half a tick short of the duration, so that no boundary falls on
        # an exact tie: with the clock as t - t0 in float32, XLA on the CPU was seen to decide a
        # tie differently for different consumers of the flag in one program (the step's start
        # time moved on, its count did not), and to evaluate the new step's first tick on the old
        # step's clock (zero velocity targets at every step's first tick)
        ticks = s.ticks + 1
        boundary = ticks.astype(s.t0.dtype) * dt_ >= step_duration(p, s) - 0.5 * dt_
        k1 = s.k + 1
        avg = jnp.mean(s.buf, axis=0)
        g_sel = jnp.where(p["mode"] < 0, select(avg[0], avg[1], p), p["mode"].astype(jnp.int32))
        at_cycle = (k1 % SELECT_EVERY == 0)
        g_new = jnp.where(at_cycle, g_sel, s.g)
        first = jnp.where(p["mode"] < 0, p["initial"], p["mode"]).astype(jnp.int32)
        g_new = jnp.where(k1 == 1, first, g_new)
        g_new = jnp.where(k1 >= p["steps"].astype(jnp.int32), STOP, g_new).astype(jnp.int32)
        new_stance = s.land
        new_rear = s.stance
        new_land = jnp.stack([new_stance[0] + stride(p, g_new), new_rear[1]])
        n_gait = s.n_gait.at[jnp.clip(s.g, 0, 2)].add(jnp.where(boundary & (s.g < FALL), 1, 0))
        changed = (g_new != s.g) & (g_new < FALL)
        nb = SBGState(
            t0=t, k=k1, g=g_new, trans=changed, side=1 - s.side, rear=new_rear, stance=new_stance,
            land=new_land, c0=s.com, v0=s.vel, a0=s.acc, com=s.com, vel=s.vel, acc=s.acc, buf=s.buf, bi=s.bi,
            avg=jnp.where(at_cycle, avg, s.avg), selected=at_cycle,
            t_done=jnp.where(k1 == p["steps"].astype(jnp.int32), t, s.t_done),
            defensive=s.defensive | (g_new == FALL), n_gait=n_gait, n_trans=s.n_trans + changed.astype(jnp.int32),
            waist=s.waist, wvel=s.wvel, stab_x=s.com[:2], stab_v=s.vel[:2], n_clip=s.n_clip, ticks=jnp.int32(0))
        s = jax.tree_util.tree_map(lambda a, b: jnp.where(boundary, a, b), nb, s._replace(n_gait=n_gait, ticks=ticks))
        tau = s.ticks.astype(s.t0.dtype) * dt_
        one = jnp.ones_like(tau)
        ref = lambda x: reference(p, s, x)  # noqa: E731
        (q, com, waist, ankles), (qd, vel, wvel, _) = jax.jvp(ref, (tau,), (one,))
        acc = jax.jvp(lambda x: jax.jvp(lambda y: reference(p, s, y)[1], (x,), (one,))[1], (tau,), (one,))[1]
        # algorithm 2, step 2 (Fig. 4): during a transition, the single-mass model's CoM follows
        # the spline with its ZMP kept inside the planted feet's polygon, (L8)-(L9)
        t_tr = jnp.where(s.k == 0, p["t_start"], p["t_tr"])
        in_tr = tau < t_tr
        use_stab = ((p["transition"] > 1.5) & (p["stabiliser"] > 0.5) & s.trans & (s.g < FALL)
                    & (in_tr | (p["stab_through"] > 0.5)))
        hs = jnp.asarray(half_sole, com.dtype)
        lo2, hi2 = support_box(jnp.stack([s.rear, s.stance]), hs, p["stab_margin"])  # both soles planted
        lo1, hi1 = support_box(s.stance[None, :], hs, p["stab_margin"])  # the stance sole alone
        lo, hi = jnp.where(in_tr, lo2, lo1), jnp.where(in_tr, hi2, hi1)
        sx, sv, sa, _, clipped = stabilise(s.stab_x, s.stab_v, com[:2], vel[:2], acc[:2], com[2], lo, hi,
                                           jnp.asarray(dt_, com.dtype), p["stab_kp"], p["stab_kd"])
        com_st = jnp.concatenate([sx, com[2:]])
        vel_st = jnp.concatenate([sv, vel[2:]])
        (q_st, w_st), (qd_st, wv_st) = jax.jvp(lambda c: joints(c, ankles), (com_st,), (vel_st,))
        q, qd = jnp.where(use_stab, q_st, q), jnp.where(use_stab, qd_st, qd)
        waist, wvel = jnp.where(use_stab, w_st, waist), jnp.where(use_stab, wv_st, wvel)
        com, vel = jnp.where(use_stab, com_st, com), jnp.where(use_stab, vel_st, vel)
        acc = jnp.where(use_stab, jnp.concatenate([sa, acc[2:]]), acc)
        s = s._replace(com=com, vel=vel, acc=acc, waist=waist, wvel=wvel,
                       stab_x=jnp.where(use_stab, sx, com[:2]), stab_v=jnp.where(use_stab, sv, vel[:2]),
                       n_clip=s.n_clip + (use_stab & clipped).astype(jnp.int32))
        return s, Targets(q, qd)

    return Gait("sbg", params, init, step)


__all__ = ["AVG_WINDOW", "FALL", "MLIP", "MPG", "STATIC", "STOP", "INITIAL", "MODES", "SBGState", "SELECT_EVERY", "TRANSITIONS", "sbg", "sbg_params",
           "select"]
