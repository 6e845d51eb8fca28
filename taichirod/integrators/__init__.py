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

DEFAULT = "implicit"
"""The integrator of a scene or a Simulation that names none: it reproduces ab2 at a
fraction of the cost (README "Speed and accuracy")."""


def make_integrator(name, model, state, **options):
    """The integrator called ``name``; ``options`` go to its constructor (e.g. tol)."""
    if name not in INTEGRATORS:
        raise ValueError(f"integrator.name: unknown integrator {name!r} (choose from {sorted(INTEGRATORS)})")
    module, cls = INTEGRATORS[name].split(":")
    return getattr(import_module(f".{module}", __name__), cls)(model, state, **options)
