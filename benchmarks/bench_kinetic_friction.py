"""The kinetic-friction study's implicit pushes against AB2, the paper's integrator at its
dt = 1e-7: the states and tips where the study's diagram was in doubt, with the implicit's old
step control (friction switches not located) at tol 1e-5 and 1e-8, and with the studies' control
(tol 1e-5, switches located within 1e-6: phase_diagram.STEP_CONTROL). With v_th = 0.01 delta_x / delta_t = 5 u: the cell (0.30, 0.275)
on the P boundary, mu = 0.35 and 0.4 across the P -> slip strain, mu = 0.4 and 0.55 pushed in
steps of 0.05; without a threshold: mu = 0.325, whose slip is PS at tol 1e-7 and CS at 1e-8.

    python benchmarks/bench_kinetic_friction.py   # -> benchmarks/results/kinetic_friction_ab2.json
                                                  #    (~25 min on 2 cores: AB2 takes ~1e8 steps per push)
    python benchmarks/bench_kinetic_friction.py --events   # reruns only the studies' control, against
                                                           # the runs already in that file
"""
import json
import sys
import time
from pathlib import Path

from taichirod.executor import run_tasks
from taichirod.studies.kinetic_friction import THRESHOLDS
from taichirod.studies.phase_diagram import STEP_CONTROL
from taichirod.studies.pushes import push_sweep

ROOT = Path(__file__).resolve().parents[1]
V_TH = THRESHOLDS["0.01 dx/dt"]
CASES = {"mu0.30_v5_to0.30": ((0.3,), 0.3, 0.025, V_TH), "mu0.35_v5_to0.35": ((0.35,), 0.35, 0.025, V_TH),
         "mu0.40_v5_to0.35": ((0.4,), 0.35, 0.025, V_TH), "mu0.40_v5_to0.50_by0.05": ((0.4,), 0.5, 0.05, V_TH),
         "mu0.55_v5_to0.50_by0.05": ((0.55,), 0.5, 0.05, V_TH), "mu0.325_none_to0.35": ((0.325,), 0.35, 0.025, None)}
"""name -> (mu, eps_max, d_eps, v_th)."""
RUNS = {"ab2": ("ab2", None), "implicit_tol1e-5": ("implicit", {"tol": 1e-5, "event_tol": 0.0}),
        "implicit_tol1e-08": ("implicit", {"tol": 1e-8, "event_tol": 0.0}), "implicit_events": ("implicit", STEP_CONTROL)}
"""name -> (integrator, its options)."""


def push(mu, eps_max, d_eps, v_th, integrator, options):
    """A task: the rows of one push, and its wall time."""
    t0 = time.perf_counter()
    rows, _, _ = push_sweep(mu, eps_max=eps_max, d_eps=d_eps, integrator=integrator, integrator_options=options,
                            **({} if v_th is None else {"v_th": v_th}))
    return {"rows": [{k: r[k] for k in ("rod", "eps_y", "state", "x_end_over_L")} for r in rows],
            "wall_s": time.perf_counter() - t0}


def main(events_only: bool):
    path = ROOT / "benchmarks" / "results" / "kinetic_friction_ab2.json"
    runs = ["implicit_events"] if events_only else list(RUNS)
    tasks = [(f"{case}-{run}", (*CASES[case], *RUNS[run])) for case in CASES for run in runs]
    results, _, _ = run_tasks(push, tasks)
    out = json.loads(path.read_text())["runs"] if events_only else {}
    out.update(zip((k for k, _ in tasks), results))
    summary = {}
    for case in CASES:
        ref = out[f"{case}-ab2"]["rows"]
        for run in list(RUNS)[1:]:
            rows = out[f"{case}-{run}"]["rows"]
            summary[f"{case}-{run}"] = {
                "states_agree": [a["state"] for a in rows] == [b["state"] for b in ref],
                "max_x_end_difference_over_L": max(abs(a["x_end_over_L"] - b["x_end_over_L"])
                                                   for a, b in zip(rows, ref))}
            print(f"{case:22s} {run:18s} states {'agree' if summary[f'{case}-{run}']['states_agree'] else 'DIFFER'}"
                  f" with AB2, max |dx_end| / L = {summary[f'{case}-{run}']['max_x_end_difference_over_L']:.2e}")
    path.write_text(json.dumps({"cases": CASES, "summary": summary, "runs": out}, indent=1))
    print(f"-> {path}")


if __name__ == "__main__":
    main("--events" in sys.argv[1:])
