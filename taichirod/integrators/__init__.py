"""Integrators share one interface: ``advance(n_steps, dt, clamp_v)`` (advance the time
n_steps * dt), ``dt_max()`` (stability bound), ``default_dt()``, and ``publish_forces()``
(fill state.f, f_s and friction with the forces the integrator applies, for the observers).

The clamp (beads N-2, N-1) is prescribed: its height follows the protocol's clamp
velocity exactly; every other bead follows gamma dr/dt = F (SM Eq. 1).
"""
from .ab2 import AdamsBashforth2
from .implicit import BackwardEuler
from .incremental import IncrementalMinimisation

INTEGRATORS = {"ab2": AdamsBashforth2, "implicit": BackwardEuler,
               "incremental": IncrementalMinimisation}


def make_integrator(name, model, state, **options):
    """The integrator called ``name``; ``options`` go to its constructor (e.g. tol)."""
    try:
        cls = INTEGRATORS[name]
    except KeyError:
        raise ValueError(f"integrator.name: unknown integrator {name!r} (choose from {sorted(INTEGRATORS)})")
    return cls(model, state, **options)
