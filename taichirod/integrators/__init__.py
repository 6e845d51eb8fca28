"""Integrators share one interface: ``advance(n_steps, dt, clamp_v)`` (advance the time
n_steps * dt), ``dt_max()`` (stability bound), ``default_dt()``, ``publish_forces()``
(fill state.f, f_s and friction with the forces the integrator applies, for the observers)
and ``stats()`` (per-rod counts of what its step control did, for summary.json).

The clamp (beads N-2, N-1) is prescribed: its height follows the protocol's clamp
velocity exactly; every other bead follows gamma dr/dt = F (SM Eq. 1).

INTEGRATORS is the one list of them: the scene schema, the CLI and ``Simulation`` read it
(a new integrator is one module and one entry here). Their modules are imported when one is
made, so that reading a scene does not import Taichi.
"""
from importlib import import_module

INTEGRATORS = {"ab2": "ab2:AdamsBashforth2",
               "implicit": "implicit:BackwardEuler",
               "incremental": "incremental:IncrementalMinimisation"}
"""name -> module:class."""

CREEP_LENGTH = 1e-6
"""The incremental solver's default creep length eps [b0], which smooths static friction
(incremental.py). On tests/test_settle.py's 14 L_g feeds, against the whole string solved at
eps = 1e-6: at 1e-7 every bead within 0.8e-3 and 2.8e-3 L_g, at 1e-5 within 4.9e-3 and 1.0e-2 L_g;
settled (settle.py), 9e-5 L_g at 1e-6, but 1.4e-2 and 0.11 L_g at 1e-5 (0.22 L_g at 3e-6, with
friction between strings): a held bead does not creep as the smoothed friction lets it. So eps
stays 1e-6, though 1e-5 takes the thin string's stacked feed through 3x fewer factorisations
(README "Coiling physics", Speed)."""

SELF_CREEP_LENGTH = 1e-5
"""The creep length eps_self [b0] of the friction between string and string (pair_friction.py).
At 1e-5 instead of CREEP_LENGTH the thin string's stacked feed (the coiling study's
thin_mu_self1_45, seed 1) needs 14,910 factorisations instead of 30,566 and 65 s of stepping
instead of 160 s (side by side), and lays the same coil (R_C 1.2196 against 1.2183 L_g, its
standard error 0.0066); over the eight draws of the feeder's noise 3 are steady either way and
the fourth loop is 1.178 +- 0.026 against 1.181 +- 0.024 L_g. On a 24 L_g feed with pairs in
contact, settled and whole strings agree within 3.7e-4 L_g, and the whole string moves 1.6e-3
L_g from eps_self = 1e-6 (tests/test_settle.py). The substrate's eps cannot follow: a bead that
settling holds does not creep as the smoothed friction lets it (CREEP_LENGTH)."""

DEFAULT = "implicit"
"""The integrator of a scene or a Simulation that names none: it reproduces ab2 at a
fraction of the cost (README "Speed and accuracy")."""


def make_integrator(name, model, state, **options):
    """The integrator called ``name``; ``options`` go to its constructor (e.g. tol)."""
    if name not in INTEGRATORS:
        raise ValueError(f"integrator.name: unknown integrator {name!r} (choose from {sorted(INTEGRATORS)})")
    module, cls = INTEGRATORS[name].split(":")
    return getattr(import_module(f".{module}", __name__), cls)(model, state, **options)
