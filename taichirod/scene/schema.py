"""The scene schema: every table strict (an unknown key is an error), every field typed,
bounded and documented with its unit. Units are the paper's: length 2 b0, velocity u,
force gamma u, time 2 b0 / u, with b0 the bond of the paper's N = 30 chain."""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Rod(Strict):
    dim: Literal[2, 3] = Field(2, description="spatial dimension; axis 1 (y) is the vertical")
    N: int = Field(30, ge=3, description="number of beads; beads N-1, N (1-based) are the clamp")
    length: Optional[float] = Field(None, gt=0, description="strip length L from tip to clamp "
                                    "[2 b0]; default (N-2)/2, the paper's chain of bond b0")
    k_b: float = Field(9.0e4, gt=0, description="bending stiffness [gamma u b0]")
    k_st: float = Field(2.25e5, gt=0, description="stretching stiffness [gamma u / b0]")
    k_ex: float = Field(5.0e2, ge=0, description="excluded-volume stiffness [gamma u / b0]")
    eps_LJ: float = Field(1.0 / 12.0, gt=0, description="substrate LJ depth [gamma u b0]")
    initial: Literal["straight", "buckled"] = Field(
        "straight", description="straight: the SM's vertical chain with x noise; buckled: the "
        "linear-theory pinned shape at protocol.eps_start")


class Substrate(Strict):
    enabled: bool = Field(True, description="LJ normal force and Coulomb-Amontons friction")
    mu: float = Field(1.0, ge=0, description="static friction coefficient [-]")
    mu_k_ratio: float = Field(0.8, ge=0, le=1, description="mu_k / mu [-]")
    v_th: Optional[float] = Field(None, gt=0, description="static friction only while the "
                                  "in-plane speed is below v_th [u]; default: no threshold")


class SelfContact(Strict):
    enabled: bool = Field(True, description="excluded volume between beads |i - j| >= 2")


class Gravity(Strict):
    L_over_Lg: float = Field(0.0, ge=0, description="L / L_g, L_g = (EI / rho g)^(1/3); 0: off")


class Protocol(Strict):
    kind: Literal["push", "pull", "cycle"] = Field("push", description="clamp schedule")
    eps_max: float = Field(0.7, gt=0, lt=1, description="largest vertical strain 1 - y0/L [-]")
    d_eps: float = Field(0.025, gt=0, lt=1, description="strain increment [-]")
    wait_factor: float = Field(2.0, ge=0, description="t_wait / t_push [-]")
    eps_start: float = Field(0.0, ge=0, lt=1, description="strain at which the run starts [-]")
    settle: float = Field(0.0, ge=0, description="time for which a start relaxes with its tip "
                          "held (friction without limit) before the protocol [2 b0 / u]")

    @model_validator(mode="after")
    def _order(self):
        if self.eps_start > self.eps_max:
            raise ValueError(f"protocol.eps_start: must be <= eps_max = {self.eps_max}, got {self.eps_start}")
        return self


class Integrator(Strict):
    name: Literal["ab2"] = Field("ab2", description="ab2: the paper's Adams-Bashforth 2")
    dt: Optional[float] = Field(None, gt=0, description="time step [2 b0 / u]; default: the "
                                "paper's 1e-7, scaled with the stability bound")
    chunk: int = Field(200_000, ge=1, description="time steps per kernel launch")


class Sweep(Strict):
    mu: Optional[list[float]] = Field(None, min_length=1, description="a batch over mu [-]")


class Output(Strict):
    progress: bool = Field(True, description="progress bar on stderr")


class Scene(Strict):
    include: Optional[str] = Field(None, description="a TOML file whose tables this one overrides")
    seed: int = Field(0, ge=0, description="seed of the initial noise")
    rod: Rod = Rod()
    substrate: Substrate = Substrate()
    self_contact: SelfContact = SelfContact()
    gravity: Gravity = Gravity()
    protocol: Protocol = Protocol()
    integrator: Integrator = Integrator()
    sweep: Sweep = Sweep()
    output: Output = Output()

    @model_validator(mode="after")
    def _mu(self):
        for m in self.sweep.mu or []:
            if m < 0:
                raise ValueError(f"sweep.mu: every value must be >= 0, got {m}")
        return self
