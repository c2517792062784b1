"""The Minitaur seed's efficiency metric: cost of transport, Minitaur eq. (1) (section I-A).

    CoT = P_in,avg / (m_sys g v_avg) = E_in,tot / (m_sys g d_tot)                (Minitaur eq. (1))

with E_in,tot the electrical input energy (J) over a fixed window of steady-state locomotion,
m_sys the total system mass (kg), g = 9.81 m/s^2 and d_tot the distance (m) travelled over the
same window (here along the initial heading). The two forms agree because P_in,avg = E / T and
v_avg = d / T share the window length T. A gait that failed or made no forward progress has
CoT = inf (the seed's unstable gaits get "very high CoT evaluations"; ours are marked, not
guessed). :func:`gaitjax.metrics.finalize` calls :func:`cost_of_transport` once per rollout.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gaitjax.metrics import G


def cost_of_transport(energy, mass, distance, moving) -> jax.Array:
    """CoT = E / (m g d), Minitaur eq. (1): dimensionless, scalar (or broadcast shapes).

    Args:
      energy: energy put in over the window (J): the electrical input for the seed's CoT; the
        positive mechanical work gives ``cot_mech``; the total (motors plus electronics) gives
        RHex's f_e, which is the same ratio (:func:`gaitjax.metrics.rhex.specific_resistance`).
      mass: total system mass m_sys (kg).
      distance: distance travelled along the heading over the window (m).
      moving: bool, the rollout neither failed nor went backwards (distance > 0); where False the
        result is inf, and the division never sees a zero distance.
    """
    denom = mass * G * jnp.where(moving, distance, 1.0)  # m_sys g d_tot
    return jnp.where(moving, energy / denom, jnp.inf)  # Minitaur eq. (1): E_in,tot / (m_sys g d_tot)


__all__ = ["cost_of_transport"]
