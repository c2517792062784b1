"""Terrains as batched model-field overrides, so that a terrain is one more sweep axis.

Every terrain is a handful of numbers that one compiled rollout takes as traced values:

- Coulomb friction of the foot-floor contact pairs (``pair_friction``);
- contact softness, the pairs' ``solref`` (time constant, damping ratio): a soft ground lets
  the feet sink and rebound;
- bumps: the floor under each foot is raised by a smooth random height field
  ``z(x, y) = r sqrt(2/N) sum_n sin(k_n . (x, y) + p_n)``, (G1) (N = 6 waves, wavelengths 0.15 to
  0.6 m, random directions and phases drawn from ``terrain.patch``, RMS height r), applied every
  control tick as the foot pairs' contact margin (MuJoCo's contact activates at distance
  < margin and its reference position is distance - margin, so a margin is a raised floor);
- slopes, as a tilted gravity vector (``opt.gravity``): ``terrain.climb`` rises along +x, the
  direction of travel (hill climbing), ``terrain.traverse`` rises toward +y, the robot's left
  (hill traversal).

``terrain.kind`` picks a named terrain; its number interpolates between the two presets
(0 = linoleum, 1 = grass), so both are one batched evaluation. ``terrain.patch`` numbers the
patch of bumpy ground: every rollout of a sweep walks on the same patch unless the patch is an
axis, which then repeats each gait on other ground (the seed's "experiment" of two trials).
The presets:

================  ========  =================  ========
terrain           friction  solref (s, ratio)  bumps (RMS)
================  ========  =================  ========
linoleum          0.9       0.005, 1.0         0
grass             0.6       0.025, 0.7         0.012 m
================  ========  =================  ========

(RHex's rubber feet on linoleum: stiff, high friction, flat. Grass: soft, lower friction, uneven.)

Each property can also be set on its own, over what ``terrain.kind`` gives:
``terrain.friction``, ``terrain.timeconst`` (s), ``terrain.dampratio`` and ``terrain.roughness``
(m, RMS); a negative value (the default, -1) keeps the kind's. So a sweep can change one property
of a terrain at a time (grass without its bumps: ``terrain.kind = "grass"``,
``terrain.roughness = 0``).

Where the grass values come from (the seed gives none; "grass" is its lawn, dry, outdoors):

- **Friction 0.6.** Published friction on grass is for vehicle tyres and shoes: a wet grassy
  field gives about 0.20 for a sliding car tyre and loose moist dirt 0.60-0.65 (R. K. Noon,
  *Engineering Analysis of Vehicular Accidents*, CRC Press 1994, table of average
  coefficients); on roadside grasses a lightly loaded dragged part-tyre reads much higher than
  a locked heavy wheel, and wet grass lower than dry (P. D. Cenek, N. J. Jamieson,
  M. W. McLarin, "Frictional characteristics of roadside grass types", Opus International
  Consultants). RHex's feet are lightly loaded rubber (about 27 N each on three feet) on dry
  grass, so the value lies above the wet-tyre 0.2; no source gives it for such a foot, and the
  criterion is: below linoleum's 0.9, at the dry-soil end of Noon's range, 0.6.
- **Compliance, solref (0.025 s, 0.7).** MuJoCo's reference spring of a contact has, per unit
  effective mass, stiffness 1 / (timeconst^2 dampratio^2) and damping 2 / timeconst (MuJoCo
  documentation, Computation: solver parameters). For a foot carrying a third of RHex 1.5
  (2.7 kg) that is about 9 kN/m, a static sinkage of about 3 mm, against about 0.1 mm on
  linoleum (0.005 s, 1.0). No stiffness of lawn at a 2 cm foot was found; sports-turf
  standards give hardness instead (FIFA asks 70-85 gmax of a natural pitch by the Clegg
  impact hammer, as cited in "Variations in surface hardness in response to simulated traffic
  between stabilized cool-season turf systems", Engineering of Sport 15, 2024), which needs an
  impact model to become a stiffness. The criterion: a sinkage of millimetres under the
  standing load, the order of the deformation of turf under a foot. Natural turf deforms
  plastically with a large hysteresis (energy absorbing; "High load stress-strain property of
  natural turf ...", Proceedings 49(1) 142, 2020): dampratio 0.7 gives a coefficient of
  restitution exp(-pi z / sqrt(1 - z^2)) of about 0.05, so the contact already returns almost
  none of the impact's energy, and the value stays.
- **Roughness, 12 mm RMS, wavelengths 0.15-0.6 m.** No height statistics of a lawn at the
  scale of a foot were found. The criterion: the seed's grass is a disturbance ("rougher
  terrains, ie with more disturbances"), not an obstacle course, so the bumps are small
  against the leg (12 mm RMS is 7.5 % of the 0.16 m leg) and their wavelengths span one to
  four foot spacings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax.params import ModelParam, ParamSpec


@dataclass(frozen=True)
class TerrainPreset:
    friction: float
    timeconst: float
    dampratio: float
    roughness: float  #: RMS height of the bumps (m)


PRESETS = {
    "linoleum": TerrainPreset(friction=0.9, timeconst=0.005, dampratio=1.0, roughness=0.0),
    "grass": TerrainPreset(friction=0.6, timeconst=0.025, dampratio=0.7, roughness=0.012),
}
KINDS = {"linoleum": 0.0, "grass": 1.0}
N_WAVES = 6
WAVELENGTH = (0.15, 0.6)  # m
#: seed of the terrain's PRNG key, into which the patch number is folded
KEY_SALT = 0x7E77


def _lerp(name: str, v):
    a = getattr(PRESETS["linoleum"], name)
    b = getattr(PRESETS["grass"], name)
    return a + (b - a) * v


#: the properties that can be set apart from ``terrain.kind``: (unit, upper bound, doc)
OVERRIDES = {
    "friction": ("1", 3.0, "Coulomb friction of the feet on the floor"),
    "timeconst": ("s", 0.2, "contact time constant (solref[0]): larger is softer ground"),
    "dampratio": ("1", 5.0, "contact damping ratio (solref[1])"),
    "roughness": ("m", 0.1, "RMS height of the bumps"),
}


def property_value(name: str, kind, override):
    """Terrain property ``name``: ``override`` where it is 0 or more, else the value of
    ``terrain.kind`` (traced)."""
    return jnp.where(jnp.asarray(override) >= 0, override, _lerp(name, kind))


def rot_y(a):
    c, s = jnp.cos(a), jnp.sin(a)
    return jnp.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_x(a):
    c, s = jnp.cos(a), jnp.sin(a)
    return jnp.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def terrain_params(pair_ids, *, default: str = "linoleum") -> tuple[ModelParam, ...]:
    """Model-field overrides of the terrain, for the contact pairs ``pair_ids`` (all floor pairs).

    ``terrain.kind`` sets friction and softness of those pairs (the bumps are applied per tick by
    :class:`Ground`); the slopes tilt gravity.
    """
    ids = np.asarray(pair_ids, dtype=np.int64)

    def kind(mx, v):
        mu = _lerp("friction", v)
        pf = mx.pair_friction.at[ids, 0].set(mu).at[ids, 1].set(mu)
        sr = mx.pair_solref.at[ids, 0].set(_lerp("timeconst", v)).at[ids, 1].set(_lerp("dampratio", v))
        return mx.replace(pair_friction=pf, pair_solref=sr)

    def climb(mx, a):  # the floor rises along +x: gravity tilts backward, R_y(a) g
        return mx.replace(opt=mx.opt.replace(gravity=rot_y(a).astype(mx.opt.gravity.dtype) @ mx.opt.gravity))

    def traverse(mx, a):  # the floor rises toward +y: gravity tilts toward -y, R_x(-a) g
        return mx.replace(opt=mx.opt.replace(gravity=_rot_x(-a).astype(mx.opt.gravity.dtype) @ mx.opt.gravity))

    # where each property lives on the floor pairs: (mjx.Model field, its columns)
    fields = {"friction": ("pair_friction", (0, 1)), "timeconst": ("pair_solref", (0,)),
              "dampratio": ("pair_solref", (1,))}

    def override(name):
        if name not in fields:
            return lambda mx, v: mx  # roughness: applied per tick by Ground.update
        field, cols = fields[name]

        def apply(mx, v):
            a = getattr(mx, field)
            for c in cols:  # v where it is 0 or more, else what terrain.kind set
                a = a.at[ids, c].set(jnp.where(v >= 0, v, a[ids, c]).astype(a.dtype))
            return mx.replace(**{field: a})

        return apply

    props = tuple(
        ModelParam(ParamSpec(f"terrain.{name}", -1.0, unit, -1.0, hi,
                             f"{doc}; negative: terrain.kind's value"), override(name))
        for name, (unit, hi, doc) in OVERRIDES.items())
    return (
        ModelParam(ParamSpec("terrain.patch", 0.0, "1", 0.0, 2.0**31 - 1,
                             "which patch of bumpy ground (its random waves; an integer)"),
                   lambda mx, v: mx),
        ModelParam(ParamSpec("terrain.kind", default, "1", doc="ground: linoleum (stiff, flat) or grass "
                             "(soft, lower friction, bumpy)", choices=KINDS), kind),
        ModelParam(ParamSpec("terrain.climb", 0.0, "rad", -math.pi / 3, math.pi / 3,
                             "slope rising in the direction of travel (+x)", display=(math.pi / 180, "degree")),
                   climb),
        ModelParam(ParamSpec("terrain.traverse", 0.0, "rad", -math.pi / 3, math.pi / 3,
                             "slope rising to the robot's left (+y)", display=(math.pi / 180, "degree")),
                   traverse),
    ) + props  # after terrain.kind: an override replaces what the kind set


class Ground:
    """The per-tick part of a terrain: bumps under the feet as contact margins.

    Args:
      foot_pairs: contact pair ids of the feet (one per foot, the order of ``foot_geoms``).
      foot_geoms: geom ids of the foot spheres.
    """

    def __init__(self, foot_pairs, foot_geoms):
        self.foot_pairs = np.asarray(foot_pairs, dtype=np.int64)
        self.foot_geoms = np.asarray(foot_geoms, dtype=np.int64)

    def init(self, patch, dtype=jnp.float32):
        """Random waves of the bumps of patch number ``patch`` (traced): (wave vectors (N, 2)
        rad/m, phases (N,))."""
        key = jax.random.fold_in(jax.random.PRNGKey(KEY_SALT), jnp.asarray(patch).astype(jnp.uint32))
        k1, k2, k3 = jax.random.split(key, 3)
        lam = jnp.exp(jax.random.uniform(k1, (N_WAVES,), dtype, math.log(WAVELENGTH[0]),
                                         math.log(WAVELENGTH[1])))
        ang = jax.random.uniform(k2, (N_WAVES,), dtype, 0.0, 2 * math.pi)
        kvec = (2 * math.pi / lam)[:, None] * jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1)
        phase = jax.random.uniform(k3, (N_WAVES,), dtype, 0.0, 2 * math.pi)
        return kvec, phase

    @staticmethod
    def height(waves, xy, roughness):
        """Bump height (m) at points xy (..., 2) (m) for RMS height ``roughness`` (m), (G1):
        z = r sqrt(2/N) sum_n sin(k_n . xy + p_n), each sine of mean square 1/2."""
        kvec, phase = waves
        s = jnp.sin(xy @ kvec.T + phase)
        return roughness * math.sqrt(2.0 / N_WAVES) * jnp.sum(s, axis=-1)

    def update(self, mx, d, waves, kind, roughness=-1.0):
        """mjx.Model with the foot pairs' margins set to the bump height under each foot (RMS
        ``roughness`` where it is 0 or more, else ``kind``'s)."""
        r = property_value("roughness", kind, roughness)
        xy = d.geom_xpos[self.foot_geoms, :2]
        z = self.height(waves, xy, r).astype(mx.pair_margin.dtype)
        return mx.replace(pair_margin=mx.pair_margin.at[self.foot_pairs].set(z))
