"""The friction modes of a bead on the substrate (SM Eq. 9), shared by the force term, the
integrators and the observers: not touching, static (|T~| <= mu N), kinetic (mu_k N)."""

FREE, STICK, SLIP = 0, 1, 2
