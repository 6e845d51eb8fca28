"""The friction modes of a bead on the substrate (SM Eq. 9), shared by the force term, the
integrators and the observers: not touching, static (|T~| <= mu N), kinetic (mu_k N), and the
implicit solver's sliding on the threshold |T~| = mu N (a Filippov mode, reported as SLIP).
The rule itself is forces/substrate.coulomb; this module stays free of Taichi."""

FREE, STICK, SLIP, THRESHOLD = 0, 1, 2, 3
