"""The Adams-Bashforth reference of the push phase diagram on a coarse mu grid (slow: hours
of CPU at dt = 1e-7; this ships its result as data in benchmarks/data/).

    python benchmarks/phase_reference.py --mu 0.1,0.2,0.3 --dt 2e-7 --out benchmarks/data/phase_ab2_a.csv

The SM's protocol: d_eps = 0.025, t_wait = 2 t_push, up to eps_y = 0.7; N = 30, self-contact
off (a pushed strip never folds onto itself), dt = 2e-7 (the AB2 bound is 2.1e-7; the paper
used 1e-7).
"""
import argparse
import time

from taichirod.model import paper_model
from taichirod.observers.observables import ObservablesCSV
from taichirod.protocols import make_protocol
from taichirod.simulation import Simulation


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mu", required=True, help="comma-separated static friction coefficients")
    ap.add_argument("--dt", type=float, default=2e-7)
    ap.add_argument("--eps-max", type=float, default=0.7)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    model = paper_model(mu=[float(m) for m in a.mu.split(",")], self_contact=False)
    segs = make_protocol("push", model.L, model.u, a.eps_max, 0.025, 2.0)
    sim = Simulation(model, segs, integrator="ab2", dt=a.dt, observers=[ObservablesCSV(a.out)],
                     chunk=1_000_000)
    t0 = time.perf_counter()
    sim.run()
    print(f"{a.out}: {sim.state.steps} steps x {model.R} rods in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
