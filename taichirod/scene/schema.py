"""The scene schema: every table strict (an unknown key is an error), every field typed,
bounded and documented with its unit. Units are the paper's: length 2 b0, velocity u,
force gamma u, time 2 b0 / u, with b0 the bond of the paper's N = 30 chain.

A scene file may start with ``include = "other.toml"`` (or a list of files): the
loader merges those files first and this file's tables over them (``loader.py``).
"""
from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..integrators import CREEP_LENGTH, SELF_CREEP_LENGTH, DEFAULT as DEFAULT_INTEGRATOR, INTEGRATORS

POINT_FIELDS = ("velocity", "force", "contact", "friction", "curvature")
"""The point fields of a VTK frame (observers/vtk.py)."""


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class Rod(Strict):
    dim: Literal[2, 3] = Field(2, description="spatial dimension; axis 1 (y) is the vertical")
    N: int = Field(30, ge=3, description="number of beads; beads N-1, N (1-based) are the clamp")
    length: Optional[float] = Field(None, gt=0, description="strip length L from tip to clamp "
                                    "[2 b0]; default (N-2)/2, the paper's chain of bond b0")
    k_b: float = Field(9.0e4, gt=0, description="bending stiffness of the paper's chain "
                       "[gamma u b0]: EI = k_b b0^2 is held as N refines, and the Model's "
                       "per-vertex k_b = EI / b0 [gamma u (2 b0)] (model.paper_model)")
    k_st: float = Field(2.25e5, gt=0, description="stretching stiffness of the paper's chain "
                        "[gamma u / b0]: EA = k_st b0 is held, the Model's per-bond k_st = EA / b0 "
                        "[gamma u / (2 b0)]")
    eps_LJ: float = Field(1.0 / 12.0, gt=0, description="depth of the substrate's LJ wall, "
                          "per bead [gamma u b0]")
    initial: Literal["straight", "buckled"] = Field(
        "straight", description="straight: the SM's vertical chain with x noise; buckled: the "
        "linear-theory pinned shape at protocol.eps_start")
    clamp: Literal["paper", "second_order", "post"] = Field(
        "paper", description="bending stiffness of the clamp vertex: paper, k_b as everywhere; "
        "second_order, 2 k_b (half a Voronoi length: an O((b0/L)^2) clamp error, forces/bend.py); "
        "post: the clamp pair is not bonded to the string, a fixed capsule it can touch")
    noise: float = Field(1e-4, ge=0, lt=1, description="amplitude delta_x / b0 of the uniform "
                         "initial x noise of the straight chain; also the P-state tolerance [-]")
    diameter: float = Field(0.0, ge=0, description="contact diameter 2 sigma of the beads [2 b0]; "
                            "0: the bond b0 (the paper's); larger, pairs closer than it along "
                            "the chain are skipped, so the thickness holds as N refines")


class Substrate(Strict):
    enabled: bool = Field(True, description="LJ normal force and Coulomb-Amontons friction")
    mu: float = Field(1.0, ge=0, description="static friction coefficient [-]")
    mu_k: Optional[float] = Field(None, ge=0, description="kinetic friction coefficient [-]; "
                                  "instead of mu_k_ratio, not with sweep.mu")
    mu_k_ratio: Optional[float] = Field(None, ge=0, le=1, description="mu_k / mu [-]; "
                                        "default 0.8 (the SM's)")
    v_th: Optional[float] = Field(None, gt=0, description="static friction only while the "
                                  "in-plane speed is below v_th [u]; default: no threshold (implicit: "
                                  "resolve it with integrator.tol = 1e-8)")

    @model_validator(mode="after")
    def _kinetic(self):
        if self.mu_k is not None and self.mu_k_ratio is not None:
            raise ValueError("substrate.mu_k: give mu_k or mu_k_ratio, not both")
        if self.mu_k is not None and self.mu_k > self.mu:
            raise ValueError(f"substrate.mu_k: must be <= mu = {self.mu:g}, got {self.mu_k:g}")
        return self

    def kinetic_ratio(self) -> float:
        """mu_k / mu from whichever of mu_k, mu_k_ratio is given."""
        if self.mu_k is not None:
            return self.mu_k / self.mu if self.mu > 0 else 0.0
        return 0.8 if self.mu_k_ratio is None else self.mu_k_ratio


class SelfContact(Strict):
    enabled: bool = Field(True, description="excluded volume between beads |i - j| >= 2")
    k_ex: float = Field(5.0e2, ge=0, description="excluded-volume stiffness per contact pair "
                        "[gamma u / b0]")
    geometry: Literal["beads", "segments"] = Field(
        "beads", description="beads: spheres of diameter 2 sigma at the beads (the paper's, SM "
        "Eq. 4; needs 2 sigma >= b0); segments: capsules of that diameter around the bonds, "
        "for strings thinner than b0 (forces/capsules.py)")
    mu: float = Field(0.0, ge=0, description="static friction coefficient between string and "
                      "string [-]; 0: frictionless (ab2: the explicit rule on the relative "
                      "motion; incremental: a lagged dissipation; implicit refuses it)")
    mu_k: Optional[float] = Field(None, ge=0, description="kinetic friction coefficient "
                                  "between string and string (<= mu) [-]; default mu")

    @model_validator(mode="after")
    def _kinetic(self):
        if self.mu_k is not None and self.mu_k > self.mu:
            raise ValueError(f"self_contact.mu_k: must be <= mu = {self.mu:g}, got {self.mu_k:g}")
        return self


class Gravity(Strict):
    L_over_Lg: float = Field(0.0, ge=0, description="L / L_g, L_g = (EI / rho g)^(1/3); 0: off")


class Protocol(Strict):
    kind: Literal["push", "pull", "cycle", "feed"] = Field(
        "push", description="clamp schedule; the clamp always moves at u = 1")
    eps_max: float = Field(0.7, gt=0, lt=1, description="largest vertical strain 1 - y0/L [-]")
    d_eps: float = Field(0.025, gt=0, lt=1, description="strain increment [-]")
    wait_factor: float = Field(2.0, ge=0, description="t_wait / t_push [-]")
    eps_start: float = Field(0.0, ge=0, lt=1, description="strain at which the run starts [-]")
    settle: float = Field(0.0, ge=0, description="time for which a start relaxes with its tip "
                          "held (friction without limit) before the protocol [2 b0 / u]")
    height: Optional[float] = Field(None, gt=0, description="feed: height H of the clamp above "
                                    "the substrate [2 b0]")
    fed_length: Optional[float] = Field(None, gt=0, description="feed: length of string below "
                                        "the clamp at the end of the feed [2 b0]")
    n_hang: int = Field(3, ge=2, description="feed: beads hanging below the clamp at t = 0")
    samples: int = Field(100, ge=1, description="feed: records during the feed")
    wait: float = Field(0.0, ge=0, description="feed: a recorded wait after the feed, the "
                        "clamp at rest [2 b0 / u]")

    @model_validator(mode="after")
    def _order(self):
        if self.kind == "feed":
            for key in ("height", "fed_length"):
                if getattr(self, key) is None:
                    raise ValueError(f"protocol.{key}: the feed protocol needs it [2 b0]")
        if self.eps_start > self.eps_max:
            raise ValueError(f"protocol.eps_start: must be <= eps_max = {self.eps_max:g}, "
                             f"got {self.eps_start:g}")
        return self


class Integrator(Strict):
    name: Literal[tuple(INTEGRATORS)] = Field(
        DEFAULT_INTEGRATOR, description="implicit: adaptive backward Euler (the default: it reproduces "
        "ab2 at a fraction of the cost); ab2: the paper's Adams-Bashforth 2; incremental: each "
        "step an energy minimum with friction as its dissipation (the feed's method; drag = 0 "
        "is the quasi-static limit)")
    dt: Optional[float] = Field(None, gt=0, description="time step [2 b0 / u]; default: the "
                                "paper's 1e-7, scaled with the stability bound (implicit: the "
                                "time quantum of the loop, the step itself adapts; incremental: the step, default u dt = "
                                "b0 / 40)")
    chunk: int = Field(200_000, ge=1, description="time steps per kernel launch")
    tol: float = Field(1e-5, gt=0, lt=1, description="local error tolerance of the adaptive "
                       "implicit integrator, a fraction of L [-]")
    dt_init: Optional[float] = Field(None, gt=0, description="implicit: first time step, and the "
                                     "step it restarts from wherever the clamp's speed changes "
                                     "[2 b0 / u]; default 1e-3 of the step cap")
    event_tol: float = Field(0.0, ge=0, lt=1, description="implicit: a bead's switch between "
                             "sticking and sliding is located within this time [2 b0 / u] (the phase "
                             "diagrams: 1e-6 at tol 1e-5); 0: not located, which needs tol = 1e-8 "
                             "where the slip decides PS or CS")
    drag: float = Field(1.0, ge=0, description="incremental: the factor "
                        "on the drag gamma; 1 the model's dynamics, 0 the quasi-static limit "
                        "(Q / drag is the effective Q) [-]")
    eps: float = Field(CREEP_LENGTH, gt=0, lt=1, description="incremental: the creep length that "
                       "smooths static friction on the substrate, a fraction of b0 [-]")
    eps_self: float = Field(SELF_CREEP_LENGTH, gt=0, lt=1, description="incremental: the creep "
                            "length that smooths static friction between string and string "
                            "(self_contact.mu), a fraction of b0 [-]")
    passes: int = Field(1, ge=1, le=16, description="incremental: minimisations per step "
                        "while the friction coefficients change (1: SM Eq. 9 one step late)")
    settle: bool = Field(True, description="incremental: the coil laid long ago rests out of "
                         "the Newton system, woken when a step solved for the whole string moves "
                         "it (integrators/settle.py)")
    horizon: Optional[float] = Field(None, gt=0, description="incremental: the coil laid more "
                                     "than this before the touchdown rests for good, a rigid pile "
                                     "under the moving part (needs settle) [L_g]; default: none does")

    @model_validator(mode="after")
    def _horizon(self):
        if self.horizon is not None and not self.settle:
            raise ValueError("integrator.horizon: buries the settled coil, so it needs integrator.settle = true")
        return self


class Sweep(Strict):
    """A batch: one rod per entry. Lists of equal length are zipped; a single list is used
    alone, the other parameter taken from its table."""

    mu: Optional[list[float]] = Field(None, min_length=1, description="a batch over mu [-]")
    L_over_Lg: Optional[list[float]] = Field(None, min_length=1,
                                             description="a batch over L / L_g [-]")

    @model_validator(mode="after")
    def _lists(self):
        for name in ("mu", "L_over_Lg"):
            for v in getattr(self, name) or []:
                if v < 0:
                    raise ValueError(f"sweep.{name}: every value must be >= 0, got {v:g}")
        if self.mu and self.L_over_Lg and len(self.mu) != len(self.L_over_Lg):
            raise ValueError(f"sweep: mu and L_over_Lg are zipped and must have the same "
                             f"length, got {len(self.mu)} and {len(self.L_over_Lg)}")
        return self


class Output(Strict):
    dir: Optional[str] = Field(None, description="output folder when run has no --out, "
                               "relative to the working directory")
    vtk: bool = Field(True, description="write the VTK series (frames/ and series.pvd)")
    every: Optional[float] = Field(None, gt=0, description="simulated time between VTK "
                                   "frames [2 b0 / u]; default: frames only at the records")
    fields: list[Literal[POINT_FIELDS]] = Field(list(POINT_FIELDS), min_length=1,
                                                description="point fields of the VTK frames")
    progress: bool = Field(True, description="progress bar on stderr (drawn on a terminal only)")


class Camera(Strict):
    position: Optional[list[float]] = Field(None, min_length=3, max_length=3,
                                            description="camera position [2 b0]")
    focal_point: Optional[list[float]] = Field(None, min_length=3, max_length=3,
                                               description="point looked at [2 b0]")
    view_up: Optional[list[float]] = Field(None, min_length=3, max_length=3,
                                           description="up direction of the view [-]")
    parallel_projection: Optional[bool] = Field(None, description="orthographic view")
    parallel_scale: Optional[float] = Field(None, gt=0, description="orthographic: half the "
                                            "view height [2 b0]")


class Render(Strict):
    camera: Camera = Field(Camera(), description="overrides of the automatic framing: "
                           "orthographic side view in 2D, perspective from above in 3D")
    window_size: list[Annotated[int, Field(ge=16)]] = Field(
        [960, 540], min_length=2, max_length=2, description="image width and height [pixels]")
    fps: float = Field(20.0, gt=0, description="movie frames per second [1/s]")
    field: Literal[POINT_FIELDS] = Field("friction", description="point field that colours "
                                         "the tube (vectors by magnitude)")
    tube_radius: Optional[float] = Field(None, gt=0, description="tube radius [2 b0]; "
                                         "default the bead radius b0 / 2")


class Scene(Strict):
    seed: int = Field(0, ge=0, description="seed of the initial noise")
    rod: Rod = Rod()
    substrate: Substrate = Substrate()
    self_contact: SelfContact = SelfContact()
    gravity: Gravity = Gravity()
    protocol: Protocol = Protocol()
    integrator: Integrator = Integrator()
    sweep: Sweep = Sweep()
    output: Output = Output()
    render: Render = Render()

    @model_validator(mode="after")
    def _kinetic_sweep(self):
        if self.substrate.mu_k is not None and self.sweep.mu:
            raise ValueError("substrate.mu_k: cannot follow sweep.mu; give mu_k_ratio instead")
        return self
