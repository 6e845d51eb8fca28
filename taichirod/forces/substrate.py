"""The substrate, SM Eqs. (8)-(9): the normal force N_i = -dU_LJ/dy_i for y_i < y_c = 2^(1/6) sigma,
U_LJ = eps_LJ (sigma^12/y^12 - sigma^6/y^6) (shifted to 0 at y_c), and Coulomb-Amontons friction:
T_j = -T~_j while |T~_j| <= mu N_j (stick), else -mu_k N_j T~_j / |T~_j| (slip),
T~_j the in-plane part of the internal force. Must run after the internal terms."""
import taichi as ti

from ..friction import FREE, SLIP, STICK


def lj_force(y, eps, sig):
    """N(y) = -dU_LJ/dy = eps sigma^12 / y^13 (12 - 6 y^6 / sigma^6), for y < y_c: plain
    arithmetic, for Python (numpy) and, as lj_normal, for Taichi."""
    q6 = (sig / y) ** 6
    return eps * q6 * (12.0 * q6 - 6.0) / y


lj_normal = ti.func(lj_force)


@ti.func
def lj_stiffness(y, eps, sig):
    """-dN/dy = eps (156 sigma^12 / y^14 - 42 sigma^6 / y^8) > 0 near the wall."""
    q6 = (sig / y) ** 6
    return eps * q6 * (156.0 * q6 - 42.0) / (y * y)


def build(model, state):
    x, f, f_s, v, friction = state.x, state.f, state.f_s, state.v, state.friction
    mu, mu_k, n_free = state.mu, state.mu_k, state.n_free
    N, D, eps, sig, y_c = model.N, model.dim, model.eps_LJ, model.sigma, model.y_c
    use_v_th, v_th = model.terms.v_th, model.v_th

    @ti.func
    def force(r):
        for i in range(N):
            fs = ti.Vector.zero(ti.f64, D)
            state_i = FREE
            y = x[r, i][1]
            if i < n_free[r] and y < y_c:
                n_i = lj_normal(y, eps, sig)
                t_int = f[r, i]
                t_int[1] = 0.0                    # T~: the in-plane internal force
                t_mag = t_int.norm()
                sticks = t_mag <= mu[r] * n_i
                if ti.static(use_v_th):
                    v_t = v[r, i]
                    v_t[1] = 0.0
                    sticks = sticks and (v_t.norm() < v_th or t_mag == 0.0)
                if sticks:
                    fs = -t_int
                    state_i = STICK
                else:
                    fs = -mu_k[r] * n_i / t_mag * t_int
                    state_i = SLIP
                fs[1] = n_i
            f_s[r, i] = fs
            friction[r, i] = state_i
            f[r, i] += fs

    @ti.func
    def energy(r) -> ti.f64:
        """LJ energy only: friction is not conservative."""
        e = 0.0
        for i in range(N):
            y = x[r, i][1]
            if i < n_free[r] and y < y_c:
                q6 = (sig / y) ** 6
                e += eps * (q6 * q6 - q6 + 0.25)
        return e

    return force, energy
