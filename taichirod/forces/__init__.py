"""One module per term; ``build_forces`` composes the active ones into one ti.func.

Each module's ``build(model, state)`` returns ``(force, energy)``: ti.funcs of the rod
index r that add the term's force into ``state.f`` and return its energy. Only the
terms named by ``model.terms`` are built, so an inactive term is never compiled.
"""

import taichi as ti

from . import bend, excluded_volume, gravity, stretch, substrate

MODULES = {
    "stretch": stretch,
    "bend": bend,
    "excluded_volume": excluded_volume,
    "substrate": substrate,
    "gravity": gravity,
}


def build_forces(model, state, names=None):
    """ti.funcs (total_force(r), total_energy(r)) over the active terms, in the order
    internal terms -> substrate (reads the internal force) -> gravity."""
    names = model.terms.names() if names is None else list(names)
    built = [MODULES[n].build(model, state) for n in names]
    forces = [b[0] for b in built]
    energies = [b[1] for b in built]
    f = state.f

    @ti.func
    def total_force(r):
        for i in range(model.N):
            f[r, i] = ti.Vector.zero(ti.f64, model.dim)
        for k in ti.static(range(len(forces))):
            forces[k](r)

    @ti.func
    def total_energy(r) -> ti.f64:
        e = 0.0
        for k in ti.static(range(len(energies))):
            e += energies[k](r)
        return e

    return total_force, total_energy


@ti.data_oriented
class Probe:
    """Force and energy of a chosen set of terms at given positions (tests, observers)."""

    def __init__(self, model, state, names=None):
        self.state = state
        self._force, self._energy = build_forces(model, state, names)
        self.e = ti.field(ti.f64, shape=model.R)

    @ti.kernel
    def _eval(self):
        for r in range(self.e.shape[0]):
            self._force(r)
            self.e[r] = self._energy(r)

    def evaluate(self):
        """Fill state.f (and f_s, friction) and return the energy [R] of the terms."""
        self._eval()
        return self.e.to_numpy()
