"""Errors that end a run; str() is the one-line message for the user."""


class SimulationError(RuntimeError):
    """The run cannot go on (it diverged, left its model, or the adaptive step collapsed): where
    (the time, the rod, the bead), the cause and a remedy, in one line; ``record()`` for
    summary.json. The command line exits with status 3."""

    def __init__(self, cause: str, t: float | None = None, rod: int | None = None,
                 bead: int | None = None, remedy: str | None = None):
        self.cause, self.t, self.rod, self.bead, self.remedy = cause, t, rod, bead, remedy
        where = ", ".join(([f"t = {t:.6g}"] if t is not None else [])
                          + ([f"rod {rod}"] if rod is not None else [])
                          + ([f"bead {bead}"] if bead is not None else []))
        super().__init__((f"at {where}: " if where else "") + cause + (f"; {remedy}" if remedy else ""))

    def record(self) -> dict:
        return {"message": str(self), "cause": self.cause, "t": self.t, "rod": self.rod,
                "bead": self.bead, "remedy": self.remedy}
