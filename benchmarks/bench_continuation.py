"""Continuation against brute force on the seed model, the modelgen commands timed as whole processes.

Usage: python benchmarks/bench_continuation.py [--repeats 3] [--no-cold] [--scaling] [--planetary]

One run, case I, defaults, 300-3300 Hz, every fold and period doubling located:

* `modelgen sweep ... --df 5` (up and down on two cores): the brute-force reference;
* `modelgen shoot ... --no-switch` (period-1 branch) and `modelgen shoot ...` (with the period-2 branch);
* `modelgen hb ...` (default H);

each repeated (warm cache; median and min-max), plus the first `shoot` and `hb` with an empty cache, the
RK4 step of the generated kernel against the hand-written C RK4 (benchmarks/bench_kernel.py), the cost of
one continuation point split into residual, Jacobian, linear solve and stability, and with --scaling how
that cost grows with H and with the number of coordinates (spur pair, helical pair, double-mesh train).
With --planetary instead: `hb` and `shoot` with defaults on the planetary sets of PLANETARY against up and
down sweeps at 1 Hz over the same range, with the points and the largest error estimate of each.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

RANGE = ["--fmin", "300", "--fmax", "3300"]
COMMANDS = {
    "sweep up+down 5 Hz (2 cores)": ["sweep", "double-mesh-helical", *RANGE, "--df", "5"],
    "shoot, period-1 branch": ["shoot", "double-mesh-helical", *RANGE, "--no-switch"],
    "shoot, with period-2 branch": ["shoot", "double-mesh-helical", *RANGE],
    "hb, default H": ["hb", "double-mesh-helical", *RANGE],
}
MODELGEN = [sys.executable, "-m", "modelgen"]
# The planetary cases of `--planetary`: three planets as in studies/planetary_response.py, and five planets
# (z_sun = 25, z_ring = 95: the planets mesh in phase with the sun, sequentially phased against the ring),
# each over 160 Hz that hold its first jumps (five planets: a 5 Hz sweep jumps at 1515-1520, 1540-1545 and
# 1575-1580 Hz), against sweeps at 1 Hz (what resolves a jump to 1 Hz).
PLANETARY = {
    "three planets": (["--set", "n_planets=3", "--set", "z_sun=27", "--set", "z_ring=93", "--set",
                       "phase_ring_planet=1.5707963267948966", "--set", "kappa=0.4", "--set", "zeta=0.01"],
                      ["--fmin", "1380", "--fmax", "1540"]),
    "five planets": (["--set", "n_planets=5", "--set", "z_sun=25", "--set", "z_ring=95", "--set", "kappa=0.4",
                      "--set", "zeta=0.01"], ["--fmin", "1480", "--fmax", "1640"]),
}


def run(command: list[str], env: dict | None = None) -> tuple[float, str]:
    start = time.perf_counter()
    result = subprocess.run(MODELGEN + command, capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed: {result.stderr.strip()}")
    return seconds, result.stdout


def events(stdout: str) -> str:
    found = re.findall(r"(fold|period-doubling) at ([0-9.]+) Hz", stdout)
    return ", ".join(f"{'F' if k == 'fold' else 'PD'} {float(f):.3f}" for k, f in found[:6])


def compile_bytecode() -> None:
    """Byte-compile modelgen as an installation does: with PYTHONDONTWRITEBYTECODE set (as on some CI and
    sandbox machines) every process would otherwise compile each edited module again (tens of ms)."""
    import compileall

    import modelgen

    compileall.compile_dir(Path(modelgen.__file__).parent, quiet=1)


def whole_processes(repeats: int, commands: dict[str, list[str]] = COMMANDS,
                    reference_name: str = "sweep up+down 5 Hz (2 cores)", title: str = "") -> dict[str, list[float]]:
    compile_bytecode()
    times: dict[str, list[float]] = {name: [] for name in commands}
    outputs = {}
    for name, command in commands.items():
        run(command)  # warm the cache
    for _ in range(repeats):
        for name, command in commands.items():
            seconds, outputs[name] = run(command)
            times[name].append(seconds)
    reference = statistics.median(times[reference_name])
    print(f"\nwhole processes, warm cache, {repeats} repeats{title}")
    print(f"{'command':<32} {'median [s]':>10} {'min-max [s]':>13} {'sweep / it':>10}  events [Hz]")
    for name, values in times.items():
        med = statistics.median(values)
        print(f"{name:<32} {med:10.2f} {min(values):6.2f}-{max(values):<6.2f} {reference / med:10.1f}  "
              f"{events(outputs[name])}  {points(outputs[name])}")
    return times


def points(stdout: str) -> str:
    found = re.findall(r"(\d+) points", stdout)
    accuracy = re.findall(r"accuracy: largest [^0-9]*([0-9.e+-]+) at", stdout)
    return (f"{'+'.join(found)} points" if found else "") + (f", max error {accuracy[0]}" if accuracy else "")


def planetary(repeats: int, cases: tuple[str, ...] = tuple(PLANETARY)) -> None:
    from modelgen import load_model
    from modelgen.params import parse_assignments

    for case in cases:
        sets, span = PLANETARY[case]
        commands = {
            "sweep up+down 1 Hz (2 cores)": ["sweep", "planetary", *sets, *span, "--df", "1"],
            "hb, defaults": ["hb", "planetary", *sets, *span],
            "shoot --no-switch, defaults": ["shoot", "planetary", *sets, *span, "--no-switch"],
        }
        whole_processes(repeats, commands, "sweep up+down 1 Hz (2 cores)", f", planetary set, {case}")
        _, stdout = run(commands["hb, defaults"])
        chosen = int(re.search(r"harmonic balance H = (\d+)", stdout).group(1))
        model = load_model("planetary", parse_assignments(sets[1::2]))
        for harmonics in sorted({10, chosen}):
            middle = 0.5 * (float(span[1]) + float(span[3]))
            print(f"\ncost of the pieces of one point at {middle:g} Hz, {case} (H = {harmonics}, "
                  f"{model.casadi.n_dof * (2 * harmonics + 1)} HB unknowns; 200 RK4 steps), best of 5 rounds")
            for name, seconds in point_costs(model, harmonics, hill=False, f_hz=middle).items():
                if harmonics == 10 or name.startswith("HB"):
                    print(f"  {name:<48} {seconds * 1e3:8.3f} ms")


def cold_starts() -> None:
    print("\nfirst run with an empty cache (derivation, code generation, compilation included)")
    for name in ("shoot, with period-2 branch", "hb, default H"):
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, MODELGEN_CACHE_DIR=cache)
            seconds, _ = run(COMMANDS[name], env)
            warm, _ = run(COMMANDS[name], env)
        print(f"{name:<32} cold {seconds:6.1f} s, then warm {warm:5.2f} s")


def timed(function, repeats: int = 20, rounds: int = 5) -> float:
    function()
    best = np.inf
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(repeats):
            function()
        best = min(best, (time.perf_counter() - start) / repeats)
    return best


def point_costs(model, harmonics: int = 10, hill: bool = True, f_hz: float = 1420.0) -> dict[str, float]:
    """Cost of the pieces of one continuation point at ``f_hz`` (the seed's: near its upper fold), in ms."""
    from modelgen.analyses.hb import harmonic_balance, starting_guess
    from modelgen.analyses.shooting import shooting_for, shooting_start
    from modelgen.solvers.lapack import LU
    from modelgen.solvers.continuation import Linearization
    from modelgen.solvers.shooting import ShootingProblem
    from modelgen.solvers.hb import STRUCTURED_FROM
    from modelgen.solvers.low_rank import HarmonicJacobian

    omega = model.omega_from_hz(f_hz)
    p = model.casadi.parameter_vector(omega)
    hb = harmonic_balance(model, harmonics)
    X = starting_guess(model, hb, omega, p)
    R, J, Jw = hb.jacobians(X, omega, p)
    M = np.vstack([np.hstack([J, Jw[:, None]]), np.ones(len(X) + 1)])
    t0 = np.ones(len(M)) / np.sqrt(len(M))
    linear = Linearization(LU(M), t0)
    hill_hb = harmonic_balance(model, harmonics, stability="hill")
    shooting = shooting_for(model, 200, 1, 1)
    problem = ShootingProblem(shooting, p)
    x0 = shooting_start(model, omega, p, 200)
    Rs, Js, _ = problem.jacobian(x0, omega)
    Ms = np.vstack([np.hstack([Js, np.ones((len(x0), 1))]), np.ones(len(x0) + 1)])
    ts = np.ones(len(Ms)) / np.sqrt(len(Ms))
    linear_s = Linearization(LU(Ms), ts)
    structured = {}
    if hb.n_unknowns >= STRUCTURED_FROM:  # what the continuation takes there: the Jacobian's structure
        _, J_s, (Jw_s,) = hb.jacobian_columns(X, omega, p, (None,), structured=True)
        if isinstance(J_s, HarmonicJacobian):
            linear_structured = Linearization(J_s.bordered_factors(Jw_s, t0, 1.0), t0)
            structured = {
                "HB Jacobian, structured (what continuation takes)":
                    lambda: hb.jacobian_columns(X, omega, p, (None,), structured=True),
                "HB linearisation, structured": lambda: Linearization(J_s.bordered_factors(Jw_s, t0, 1.0), t0),
                "HB corrector solve, structured": lambda: linear_structured.solve(t0),
            }
    with threadpool_limits(1, "blas"):
        return {
            "HB residual": timed(lambda: hb.residual(X, omega, p)),
            "HB Jacobian (with residual)": timed(lambda: hb.jacobians(X, omega, p)),
            "HB linearisation (factors, tangent, det)": timed(lambda: Linearization(LU(M), t0)),
            "HB corrector solve (per iteration)": timed(lambda: linear.solve(t0)),
            **{name: timed(function) for name, function in structured.items()},
            "HB stability: monodromy": timed(lambda: hb.multipliers(X, omega, p)),
            **({"HB stability: Hill": timed(lambda: hill_hb.multipliers(X, omega, p), repeats=3)} if hill else {}),
            "shooting residual": timed(lambda: problem.residual(x0 + 1e-12 * np.random.rand(len(x0)), omega)),
            "shooting Jacobian (with residual)": timed(lambda: problem.jacobian(x0 + 1e-12 * np.random.rand(len(x0)),
                                                                                omega)),
            "shooting linearisation (factors, tangent, det)": timed(lambda: Linearization(LU(Ms), ts)),
            "shooting corrector solve (per iteration)": timed(lambda: linear_s.solve(ts)),
            "shooting stability: eig of monodromy": timed(lambda: np.linalg.eigvals(problem.monodromy(x0, omega))),
        }


def print_point_costs() -> None:
    from modelgen import load_model

    costs = point_costs(load_model("double-mesh-helical"))
    print("\ncost of the pieces of one continuation point at 1420 Hz (H = 10, 200 RK4 steps), best of 5 rounds")
    for name, seconds in costs.items():
        print(f"  {name:<48} {seconds * 1e3:8.3f} ms")


def scaling() -> None:
    from modelgen import load_model
    from modelgen.analyses.hb import frequency_response

    print("\nHB continuation 1300-1500 Hz against H (seed model) and against the model size (H = 10)")
    seed = load_model("double-mesh-helical")
    lo, hi = seed.omega_from_hz(1300), seed.omega_from_hz(1500)
    print(f"{'model':<22} {'H':>3} {'unknowns':>8} {'points':>6} {'time [s]':>9} {'ms/point':>9}  folds [Hz]")
    cases = [(seed, H) for H in (5, 10, 20, 40)]
    cases += [(load_model(name), 10) for name in ("spur-pair", "helical-pair")]
    for model, H in cases:
        lo_m, hi_m = model.omega_from_hz(1300), model.omega_from_hz(1500)
        frequency_response(model, lo_m, hi_m, harmonics=H)  # compile, warm
        start = time.perf_counter()
        response = frequency_response(model, lo_m, hi_m, harmonics=H)
        seconds = time.perf_counter() - start
        folds = ", ".join(f"{e.f_hz:.3f}" for e in response.folds)
        unknowns = model.casadi.n_dof * (2 * H + 1)
        print(f"{model.name:<22} {H:3d} {unknowns:8d} {len(response.points):6d} {seconds:9.2f} "
              f"{1e3 * seconds / len(response.points):9.2f}  {folds}")
    del lo, hi


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-cold", action="store_true", help="skip the empty-cache runs")
    parser.add_argument("--scaling", action="store_true", help="also the growth with H and with the model size")
    parser.add_argument("--planetary", action="store_true",
                        help="only the planetary sets (three and five planets) against 1 Hz sweeps")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at the start")
    if args.planetary:
        planetary(args.repeats)
        print(f"\nload average {os.getloadavg()[0]:.2f} at the end")
        return 0
    whole_processes(args.repeats)
    if not args.no_cold:
        cold_starts()
    sys.path.insert(0, str(Path(__file__).parent))
    import bench_kernel

    print("\nRK4 step, generated kernel against the hand-written C RK4:")
    sys.argv = [sys.argv[0], "--repeats", "3"]
    bench_kernel.main()
    print_point_costs()
    if args.scaling:
        scaling()
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
