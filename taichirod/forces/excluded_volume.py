"""Excluded volume, SM Eq. (4): U_ex = k_ex/2 sum_{|i-j|>=2} (r_ij - 2 sigma)^2 Theta(2 sigma - r_ij),
F_i = -k_ex (r_ij - 2 sigma) Theta(2 sigma - r_ij) n_ij. All pairs: O(N^2) per step."""
import taichi as ti


def build(model, state):
    x, f = state.x, state.f
    N, k_ex, d0 = model.N, model.k_ex, 2.0 * model.sigma

    @ti.func
    def force(r):
        for i in range(N):
            for j in range(i + 2, N):
                d = x[r, i] - x[r, j]
                rij = d.norm()
                if rij < d0:
                    p = -k_ex * (rij - d0) / rij * d
                    f[r, i] += p
                    f[r, j] -= p

    @ti.func
    def energy(r) -> ti.f64:
        e = 0.0
        for i in range(N):
            for j in range(i + 2, N):
                rij = (x[r, i] - x[r, j]).norm()
                if rij < d0:
                    e += 0.5 * k_ex * (rij - d0) ** 2
        return e

    return force, energy
