"""Command line: a thin layer over the Python API (``modelgen --help``)."""

from __future__ import annotations

import argparse
import gc
import math
from dataclasses import asdict
import os
import signal
import sys
from pathlib import Path

from .process import interrupt
from .process.errors import ModelgenError
from .params import parse_assignments
from .runner import PLOT_SUFFIXES, Run, RunSettings, check_suffix, emit
from .solvers.tolerance import DEFAULT_TOL


def _add_model_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="built-in model name, topology file (.toml) or Python file (.py)")
    parser.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter (repeatable)")
    parser.add_argument("--params", dest="parameter_file", metavar="FILE.toml", help="parameter overrides file")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.add_argument("--verbose", action="store_true",
                        help="print the seconds of each part (startup, load, setup, solve, output) on stderr")
    parser.add_argument("--digits", type=int, metavar="N",
                        help="significant digits of the numbers in the text output (17: full precision)")


def _add_integration_options(parser: argparse.ArgumentParser, settle: int = 200, record: int = 20) -> None:
    parser.add_argument("--settle-periods", type=int, default=settle, help=f"periods to settle (default {settle})")
    parser.add_argument("--record-periods", type=int, default=record, help=f"periods recorded (default {record})")
    parser.add_argument("--steps-per-period", type=int, default=200, help="RK4 steps per period (default 200)")
    parser.add_argument("--events", action="store_true",
                        help="restart the RK4 steps at every contact change (default: fixed steps across them)")


class _Parser(argparse.ArgumentParser):
    """Argument errors as one line, like every other error; options spelled out (a recorded command line is
    re-run by ``modelgen rerun``, which has to recognise them)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"modelgen: error: {message} (see '{self.prog} --help')\n")


def _add_continuation_options(parser: argparse.ArgumentParser) -> None:
    """Range and step options shared by the continuation commands (hb, shoot)."""
    parser.add_argument("--fmin", type=float, metavar="HZ")
    parser.add_argument("--fmax", type=float, metavar="HZ")
    parser.add_argument("--omega-min", type=float, help="lower end in rad per model time unit")
    parser.add_argument("--omega-max", type=float, help="upper end in rad per model time unit")
    parser.add_argument("--down", action="store_true", help="start at the upper end and continue downward")
    parser.add_argument("--ds", type=float, help="initial arclength step (default: --ds-max)")
    parser.add_argument("--ds-max", type=float,
                        help="cap on the arclength step in the RMS norm of the scaled unknowns (default 0.1); "
                             "the branch's geometry and the bifurcation guards set the steps below it")
    parser.add_argument("--tol", type=_tolerance, metavar="TOL|off",
                        help="error estimate every point must meet: the harmonics (hb) or the RK4 steps per "
                             f"period (shoot) are raised until it does (default {DEFAULT_TOL:g} where they are not "
                             "given; off: never raised)")
    parser.add_argument("--max-steps", type=int, default=5000)
    parser.add_argument("--plot", metavar="FILE.png")
    parser.add_argument("--coordinates", help="comma-separated coordinates to plot (default: all)")
    parser.add_argument("--out", metavar="FILE.json",
                        help="write the result with its continuation record (what --resume goes on from)")
    parser.add_argument("--resume", metavar="FILE.json",
                        help="go on from an interrupted run's --out file (same command); writes to it unless --out")


def _tolerance(text: str) -> float | str:
    if text.strip().lower() in ("off", "none"):
        return "off"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number or 'off': {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive number or 'off', got {text}")
    return value


def _resolution(args, name: str, default: int) -> float | None:
    """The tolerance a continuation command refines with, and its resolution option (``name``) made concrete:
    the default tolerance only where the resolution is not given."""
    given = getattr(args, name) is not None
    if not given:
        setattr(args, name, default)
    if args.tol == "off":
        return None
    return args.tol if args.tol is not None else (None if given else DEFAULT_TOL)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``modelgen`` command, one sub-parser per verb (what the CLI reference is generated
    from).
    """
    parser = _Parser(prog="modelgen", description=__doc__.split("(")[0].strip())
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("models", help="list the built-in models")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("params", help="list a model's parameters with units and defaults")
    _add_model_options(p)
    p.add_argument("--toml", action="store_true", help="print as a parameter file for --params")

    p = sub.add_parser("derive", help="equations of motion, relative coordinates, dependencies")
    _add_model_options(p)
    p.add_argument("--latex", action="store_true", help="print the equations as LaTeX")
    p.add_argument("--reduced", action="store_true", help="also print the reduced equations")
    p.add_argument("--expanded", action="store_true",
                   help="write every relative coordinate out in physical coordinates")

    p = sub.add_parser("modes", help="natural frequencies and mode shapes (in contact, mean stiffness)")
    _add_model_options(p)

    p = sub.add_parser("static", help="static mesh forces, load share and deflections")
    _add_model_options(p)
    p.add_argument("--dimensionless", action="store_true", help="deflections divided by the length scale")

    p = sub.add_parser("codegen", help="write the generated C (and a stand-alone example) for a model")
    _add_model_options(p)
    p.add_argument("--out", metavar="DIR", help="output directory (default generated/<model instance>)")
    p.add_argument("--check", action="store_true", help="only compare with DIR; exit 1 if stale")
    p.add_argument("--build", action="store_true", help="also compile into the cache and load it")

    p = sub.add_parser("export", help="export the model as an FMI 2.0 FMU (Model Exchange and Co-Simulation)")
    _add_model_options(p)
    p.add_argument("--fmu", required=True, metavar="FILE.fmu", help="the FMU to write")
    p.add_argument("--fm", type=float, metavar="HZ", help="start value of the FMU's f_mesh_hz (default omega_h/2pi)")
    p.add_argument("--steps-per-period", type=int, default=200,
                   help="start value of the Co-Simulation inner step: RK4 steps per period (default 200)")

    p = sub.add_parser("simulate", help="steady response at one mesh frequency (fixed-step RK4 on generated C)")
    _add_model_options(p)
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--fm", type=float, metavar="HZ", help="mesh frequency in Hz")
    group.add_argument("--omega", type=float, help="excitation frequency in rad per model time unit")
    _add_integration_options(p)
    p.add_argument("--state", help="initial scaled state, comma separated (default: static equilibrium)")
    p.add_argument("--plot", metavar="FILE.png", help="write time histories, phase portraits, spectrum")
    p.add_argument("--out", metavar="FILE.npz", help="write the recorded trajectory")

    p = sub.add_parser("sweep", help="frequency response by sweeping up and/or down")
    _add_model_options(p)
    p.add_argument("--fmin", type=float, required=True, metavar="HZ")
    p.add_argument("--fmax", type=float, required=True, metavar="HZ")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--df", type=float, metavar="HZ", help="frequency step")
    group.add_argument("--n", type=int, help="number of frequencies")
    p.add_argument("--direction", choices=("up", "down", "both"), default="both")
    _add_integration_options(p, settle=200, record=20)
    p.add_argument("--out", metavar="FILE", help="write results (.csv, .json or .npz)")
    p.add_argument("--plot", metavar="FILE.png", help="plot amplitude against mesh frequency")
    p.add_argument("--coordinates", help="comma-separated coordinates to plot (default: all)")
    p.add_argument("--measure", choices=("max", "amplitude", "rms"), default="max", help="plotted measure")
    p.add_argument("--serial", action="store_true", help="run up and down sweeps in one process")
    p.add_argument("--resume", metavar="FILE",
                   help="go on from an interrupted run's --out file (same command); writes to it unless --out")

    p = sub.add_parser("hb", help="frequency response by harmonic balance and arclength continuation")
    _add_model_options(p)
    _add_continuation_options(p)
    p.add_argument("--harmonics", type=int,
                   help="number of harmonics H (default 10, raised until the estimate meets --tol; a given H is kept "
                        "unless --tol is given too)")
    p.add_argument("--samples", type=int,
                   help="time samples N of the quadrature (default 4H + 2: exact for integrand harmonics up to 4H + 1)")
    p.add_argument("--nu", type=int, default=1, help="sub-harmonic order: base frequency Omega/nu")
    p.add_argument("--param", metavar="NAME", help="continue in this parameter instead (needs --pmin/--pmax and --fm)")
    p.add_argument("--pmin", type=float)
    p.add_argument("--pmax", type=float)
    p.add_argument("--fm", type=float, metavar="HZ", help="fixed mesh frequency for --param")
    p.add_argument("--stability", choices=("monodromy", "hill"), default="monodromy",
                   help="Floquet multipliers from the monodromy along the orbit (default) or Hill's method")
    p.add_argument("--overlay-sweep", type=float, metavar="DF_HZ",
                   help="also run up/down sweeps at this frequency step and draw them in the plot")

    p = sub.add_parser("shoot", help="periodic solutions by shooting with continuation, Floquet multipliers, branch switching")
    _add_model_options(p)
    _add_continuation_options(p)
    p.add_argument("--steps-per-period", type=int,
                   help="RK4 steps per excitation period (default 200, raised until the estimate meets --tol; a given "
                        "number is kept unless --tol is given too)")
    p.add_argument("--segments", type=int, default=1, help="multiple-shooting segments (1: single shooting)")
    p.add_argument("--nu", type=int, default=1, help="period multiple of the traced orbit")
    p.add_argument("--no-switch", action="store_true", help="do not follow period-doubled branches")
    p.add_argument("--fixed-steps", action="store_true",
                   help="cross the contact changes with fixed steps (default: steps restarted at each one)")

    p = sub.add_parser("boundary", help="fold and period-doubling curves in (frequency, parameter): where the jumps are")
    _add_model_options(p)
    p.add_argument("--param", required=True, metavar="NAME", help="the second parameter (kappa, zeta, T1, ...)")
    p.add_argument("--pmin", type=float, required=True)
    p.add_argument("--pmax", type=float, required=True)
    p.add_argument("--fmin", type=float, metavar="HZ", help="range of the starting frequency response")
    p.add_argument("--fmax", type=float, metavar="HZ")
    p.add_argument("--omega-min", type=float, help="lower end in rad per model time unit")
    p.add_argument("--omega-max", type=float, help="upper end in rad per model time unit")
    p.add_argument("--method", choices=("hb", "shoot"), default="hb", help="discretisation of the fold curves")
    p.add_argument("--harmonics", type=int, default=10, help="harmonics H for --method hb (default 10)")
    p.add_argument("--steps-per-period", type=int, default=200, help="RK4 steps per period for shooting")
    p.add_argument("--max-steps", type=int, default=2000, help="continuation steps per curve direction")
    p.add_argument("--plot", metavar="FILE.png")
    p.add_argument("--out", metavar="FILE.json",
                   help="write the boundary with its resume record (the responses and curves finished)")
    p.add_argument("--resume", metavar="FILE.json",
                   help="go on from an interrupted boundary's --out file (same command); writes to it unless --out")

    p = sub.add_parser("map", help="parameter map on Dask: bands, folds, dynamic factors over a grid of parameters")
    _add_model_options(p)
    p.add_argument("--grid", action="append", required=True, metavar="NAME=START:STOP:COUNT",
                   help="a grid axis (repeatable: one axis per parameter); NAME=V1,V2,... also works")
    p.add_argument("--fmin", type=float, required=True, metavar="HZ")
    p.add_argument("--fmax", type=float, required=True, metavar="HZ")
    p.add_argument("--method", choices=("hb", "shoot", "sweep"), default="hb", help="per grid point (default hb)")
    p.add_argument("--harmonics", type=int, default=10)
    p.add_argument("--steps-per-period", type=int, default=200)
    p.add_argument("--df", type=float, default=5.0, metavar="HZ", help="sweep step for --method sweep")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", metavar="FILE.nc", help="write the map as NetCDF (an xarray Dataset; what --resume goes on from)")
    p.add_argument("--resume", metavar="FILE.nc",
                   help="go on from an interrupted map's --out file (same command): only its missing points are "
                        "computed; writes to it unless --out")
    p.add_argument("--csv", metavar="FILE.csv", help="write the map as a flat CSV")
    p.add_argument("--plot", metavar="FILE.png")

    p = sub.add_parser("loadshare", help="dynamic factors and load share of every mesh, cases I and II")
    _add_model_options(p)
    p.add_argument("--fm", default="550,1155", help="comma-separated mesh frequencies in Hz (default 550,1155)")
    p.add_argument("--cases", default="I,II", help="comma-separated values of the model's 'case' parameter")
    _add_integration_options(p)
    p.add_argument("--plot", metavar="FILE.png", help="dynamic-factor time histories (paper Fig. 9 style)")
    p.add_argument("--out", metavar="FILE", help="write the rows (.json or .csv)")

    p = sub.add_parser("mesh", help="gear geometry, ISO 6336-1 stiffness and time-varying mesh stiffness per mesh "
                                    "(--set stiffness=geometry)")
    _add_model_options(p)
    p.add_argument("--plot", metavar="FILE.png", help="k over two mesh periods with the contact zones")

    p = sub.add_parser("report", help="derive, reduce, compile, statics and modes of a model in one go")
    _add_model_options(p)

    p = sub.add_parser("rerun", help="re-run the command that made a result file and say whether it reproduces")
    p.add_argument("file", help="a result file written by modelgen (.json, .csv or .npz)")
    p.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance per value (default 1e-9)")
    p.add_argument("--atol", type=float, default=1e-12, help="absolute tolerance per value (default 1e-12)")
    return parser


def _model(args):
    from .pipeline import load_model

    return load_model(args.model, parse_assignments(args.assignments), args.parameter_file)


def _emit(args, data: dict, text: str) -> None:
    emit(data, text, args.json)


# options that say where results go and how they look, not how they are computed
_PRESENTATION = {"command", "model", "assignments", "parameter_file", "json", "out", "plot", "coordinates",
                 "measure", "overlay_sweep", "resume", "serial", "argv", "dimensionless", "csv", "workers",
                 "scheduler", "verbose", "digits"}


def _run(args, models) -> Run:
    """The run of this command on ``models``: its solver settings are the options not in ``_PRESENTATION``."""
    settings = {k: v for k, v in vars(args).items() if k not in _PRESENTATION}
    return Run(RunSettings(args.command, settings, getattr(args, "model", None), getattr(args, "out", None),
                           getattr(args, "resume", None), json=bool(getattr(args, "json", False)),
                           argv=getattr(args, "argv", None)), models)


def cmd_models(args) -> int:
    """``modelgen models``: list the built-in models; returns the exit status."""
    from .catalog import BUILTIN

    data = {"models": [{"name": d.name, "summary": d.summary} for d in BUILTIN.values()]}
    text = "\n".join(f"{d.name:<22} {d.summary}" for d in BUILTIN.values())
    text += "\n\nA topology file (.toml) or a Python file defining MODEL (.py) works wherever a name does."
    _emit(args, data, text)
    return 0


def cmd_params(args) -> int:
    """``modelgen params``: list a model's parameters with units and defaults; returns the exit status."""
    model = _model(args)
    rows = []
    for p in model.definition.table:
        value = model.values[p.name]
        rows.append({
            "name": p.name, "value": value, "default": p.default, "unit": p.unit, "kind": p.kind,
            "inherits": p.inherits, "choices": list(p.choices), "description": p.description,
            "set": model.values.is_set(p.name),
        })
    if args.toml:
        lines = [f"# parameters of {model.name}; commented lines follow another parameter unless set"]
        for row in rows:
            value = f'"{row["value"]}"' if isinstance(row["value"], str) else repr(row["value"])
            follows = bool(row["inherits"]) and not row["set"]
            line = f"{row['name']} = {value}  # {row['unit']} {row['description']}".rstrip()
            lines.append(f"# {line} (follows {row['inherits']})" if follows else line)
        print("\n".join(lines))
        return 0
    lines = [f"parameters of {model.name}:", f"{'name':<16} {'value':>12} {'unit':<8} description"]
    for row in rows:
        value = row["value"] if isinstance(row["value"], str) else f"{row['value']:g}"
        extra = f" (follows {row['inherits']})" if row["inherits"] and not row["set"] else ""
        choices = f" [{'|'.join(row['choices'])}]" if row["choices"] else ""
        lines.append(f"{row['name']:<16} {value:>12} {row['unit']:<8} {row['description']}{choices}{extra}")
    _emit(args, {"model": model.name, "parameters": rows}, "\n".join(lines))
    return 0


def cmd_derive(args) -> int:
    """``modelgen derive``: equations of motion, relative coordinates, dependencies; returns the exit status."""
    from .reporting import derive_data, derive_text

    model = _model(args)
    if args.json:
        _emit(args, derive_data(model), "")
    else:
        print(derive_text(model, latex=args.latex, show_reduced=args.reduced, expanded=args.expanded))
    return 0


def cmd_modes(args) -> int:
    """``modelgen modes``: natural frequencies and mode shapes (in contact, mean stiffness); returns the exit status.
    """
    from .analyses.linear import modes
    from .reporting import modes_data, modes_text

    model = _model(args)
    result = modes(model)
    _emit(args, {**modes_data(model, result), "provenance": _run(args, [model]).provenance()},
          modes_text(model, result))
    return 0


def cmd_static(args) -> int:
    """``modelgen static``: static mesh forces, load share and deflections; returns the exit status."""
    from .analyses.linear import statics
    from .reporting import static_data, static_text

    model = _model(args)
    result = statics(model)
    _emit(args, {**static_data(model, result, args.dimensionless), "provenance": _run(args, [model]).provenance()},
          static_text(model, result, args.dimensionless))
    return 0


def cmd_codegen(args) -> int:
    """``modelgen codegen``: write the generated C (and a stand-alone example) for a model; returns the exit status.
    """
    from .numeric.codegen import generate_source, load_compiled

    model = _model(args)
    generated = generate_source(model.casadi)
    out = Path(args.out) if args.out else Path("generated") / model.name
    data = {"model": model.name, "directory": str(out), "files": sorted(generated.files)}
    if args.check:
        stale = generated.stale_files(out)
        data["stale"] = stale
        _emit(args, data, f"{out}: stale: {', '.join(stale)}" if stale else f"{out}: up to date")
        return 1 if stale else 0
    written = generated.write(out)
    text = [f"wrote {len(written)} files to {out}/: {', '.join(sorted(generated.files))}",
            f"stand-alone example: make -C {out} && {out}/simulate 1000 20"]
    if args.build:
        loaded = load_compiled(model.casadi, warn=lambda m: print(m, file=sys.stderr))
        data["backend"] = loaded.backend
        data["library"] = str(loaded.library) if loaded.library else None
        text.append(f"compiled and loaded: {loaded.library}" if loaded.library else "using the CasADi virtual machine")
    _emit(args, data, "\n".join(text))
    return 0


def cmd_mesh(args) -> int:
    """``modelgen mesh``: gear geometry, ISO 6336-1 stiffness and time-varying mesh stiffness per mesh ; returns the
    exit status.
    """
    from .analyses.mesh import mesh_data, mesh_text, plot_mesh

    model = _model(args)
    data = mesh_data(model)
    text = mesh_text(data)
    if args.plot:
        text += f"\nfigure: {plot_mesh(data, args.plot)}"
    _emit(args, {**data, "provenance": _run(args, [model]).provenance()}, text)
    return 0


def cmd_export(args) -> int:
    """``modelgen export``: export the model as an FMI 2.0 FMU (Model Exchange and Co-Simulation); returns the exit
    status.
    """
    from .fmu import export_fmu
    from .fmu.build import check_output

    check_output(args.fmu)  # before the model is derived
    progress = (lambda m: None) if args.json else (lambda m: print(f"[modelgen] {m}", file=sys.stderr))
    model = _model(args)
    result = export_fmu(model, args.fmu, f_mesh_hz=args.fm, steps_per_period=args.steps_per_period,
                        progress=progress)
    layout = result.layout
    data = {"model": model.name, "fmu": str(result.path), "fmi_version": "2.0",
            "interfaces": ["ModelExchange", "CoSimulation"], "platform": result.platform, "bytes": result.size,
            "states": layout.n_states, "event_indicators": layout.n_event_indicators,
            "variables": len(layout.variables), "seconds": {k: round(v, 3) for k, v in result.seconds.items()},
            "provenance": _run(args, [model]).provenance()}
    _emit(args, data, f"wrote {result.path} (FMI 2.0, Model Exchange and Co-Simulation, {result.platform}, "
                      f"{result.size / 1024:.0f} kB): {layout.n_states} states, {layout.n_event_indicators} event "
                      f"indicators, {len(layout.variables)} variables; {result.seconds['total']:.1f} s")
    return 0


def cmd_report(args) -> int:
    """``modelgen report``: derive, reduce, compile, statics and modes of a model in one go; returns the exit status.
    """
    from .analyses.linear import modes as natural_modes, statics
    from .numeric.codegen import generate_source, load_compiled
    from .reporting import derive_data, derive_text, modes_data, modes_text, static_data, static_text

    model = _model(args)
    progress = (lambda m: None) if args.json else (lambda m: print(f"[modelgen] {m}", file=sys.stderr))
    progress("deriving and reducing the equations")
    derived = derive_data(model)
    progress("static equilibrium and natural modes")
    static = statics(model)
    modes = natural_modes(model, static)
    progress("generating and compiling C")
    generated = generate_source(model.casadi)
    loaded = load_compiled(model.casadi, warn=lambda m: print(m, file=sys.stderr))
    data = {
        "derive": derived,
        "static": static_data(model, static),
        "modes": modes_data(model, modes),
        "codegen": {"files": sorted(generated.files), "backend": loaded.backend,
                    "library": str(loaded.library) if loaded.library else None},
        "provenance": _run(args, [model]).provenance(loaded),
    }
    text = "\n\n".join([
        derive_text(model),
        static_text(model, static),
        modes_text(model, modes),
        f"compiled C ({loaded.backend}): {loaded.library or 'virtual machine'}",
    ])
    _emit(args, data, text)
    return 0


def _settings(args):
    from .solvers.integrate import IntegrationSettings

    return IntegrationSettings(args.settle_periods, args.record_periods, args.steps_per_period, args.events)


def cmd_simulate(args) -> int:
    """``modelgen simulate``: steady response at one mesh frequency (fixed-step RK4 on generated C); returns the exit
    status.
    """
    import numpy as np

    from .analyses.steady import simulate
    from .records.results import simulation_data

    check_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    check_suffix(args.out, (".npz",), "--out")
    settings = _settings(args)
    model = _model(args)
    state = None
    if args.state:
        try:
            state = [float(v) for v in args.state.split(",")]
        except ValueError:
            raise ModelgenError(f"--state needs comma-separated numbers, got '{args.state}'") from None
    result = simulate(model, f_hz=args.fm, omega=args.omega, settings=settings, state=state)
    data = simulation_data(result)
    data["provenance"] = _run(args, [model]).provenance(model.kernel())
    if args.plot:
        from .plots import plot_simulation

        data["plot"] = str(plot_simulation(result, model.casadi, args.plot))
    if args.out:
        from .records.results import write_npz

        t = result.trajectory
        write_npz(args.out, dict(times=t.times, states=t.states, outputs=t.outputs, poincare=t.poincare,
                                 state_names=np.array(model.casadi.state_names),
                                 output_names=np.array(result.output_names)), None, data["provenance"])
        data["out"] = args.out
    _emit(args, data, _simulation_text(result, data, _wording(args, model)))
    return 0


def _simulation_text(result, data: dict, wording=None) -> str:
    s = result.summary
    scaled = wording is None or wording.scaled
    at = f"{s.f_mesh_hz:.3f} Hz (Omega/omega_h = {s.omega:.6g}; " if scaled else f"Omega = {s.omega:.6g} ("
    lines = [f"model {result.model}: steady response at {at}settle {result.settings.settle_periods}, record "
             f"{result.settings.record_periods} periods, {result.settings.steps_per_period} RK4 steps per period)",
             f"motion: {s.periodicity}", ""]
    if scaled:
        lines.append(f"{'coordinate':>10} {'max/L':>12} {'min/L':>12} {'rms/L':>12}   (L = {result.length_scale:.4g} m)")
    else:
        lines.append(f"{'coordinate':>10} {'max':>12} {'min':>12} {'rms':>12}")
    digits = wording.digits if wording is not None else None
    width = max(12, (digits or 0) + 8)
    for name, v in s.coordinates.items():
        if digits:
            row = " ".join(f"{v[k]:{width}.{digits}g}" for k in ("max", "min", "rms"))
        else:
            row = f"{v['max']:12.6f} {v['min']:12.6f} {v['rms']:12.6f}"
        unit = "" if scaled or wording is None or not wording.units.get(name) else f"   [{wording.units[name]}]"
        lines.append(f"{name:>10} {row}{unit}")
    if s.meshes:
        lines += ["", f"{'mesh':>6} {'regime':>22} {'DF max':>9} {'F max [N]':>11} {'static [N]':>11} {'share':>7}"]
        for m in s.meshes:
            lines.append(f"{m.name:>6} {m.regime:>22} {m.dynamic_factor_max:9.4f} {m.force_max_n:11.3f} "
                         f"{m.static_force_n:11.3f} {m.static_share:7.4f}")
        lines += [f"nominal static mesh force {s.nominal_mesh_force_n:.3f} N", data["dynamic_factor_definition"]]
    for key in ("plot", "out"):
        if key in data:
            lines.append(f"wrote {data[key]}")
    return "\n".join(lines)


def cmd_sweep(args) -> int:
    """``modelgen sweep``: frequency response by sweeping up and/or down; returns the exit status."""
    from .analyses.sweep import frequency_grid, sweep_frequencies
    from .measures import coordinate_indices
    from .records.results import sweep_data, write_sweep
    from .records.resume import sweep_branches

    check_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    check_suffix(args.out, (".csv", ".json", ".npz"), "--out")
    check_suffix(args.resume, (".csv", ".json", ".npz"), "--resume")
    settings = _settings(args)
    grid = frequency_grid(args.fmin, args.fmax, args.df, args.n)
    model = _model(args)
    coordinates = args.coordinates.split(",") if args.coordinates else None
    if coordinates:
        names = list(coordinate_indices(model.casadi))
        unknown = [c for c in coordinates if c not in names]
        if unknown:
            raise ModelgenError(f"unknown coordinate(s) {', '.join(unknown)} (have {', '.join(names)})")
    run = _run(args, [model])
    directions = ("up", "down") if args.direction == "both" else (args.direction,)
    resume = sweep_branches(run.stored, model, grid, directions) if run.stored else None
    progress = run.bar("sweep up" if args.direction != "down" else "sweep down")
    if not args.json:
        model.kernel()  # compile before the progress bar starts
    result = sweep_frequencies(model, grid, args.direction, settings, progress=progress, parallel=not args.serial,
                               resume=resume)
    if result.interrupted:
        run.end_line()
    provenance = run.provenance(model.kernel())
    data = sweep_data(result, provenance)
    if run.destination:
        data["out"] = str(write_sweep(result, run.destination, provenance))
    if args.plot and not result.interrupted:
        from .plots import plot_sweep

        data["plot"] = str(plot_sweep(result, args.plot, coordinates, args.measure))
    errors = [b for b in result.branches if b.error]
    lines = [f"model {result.model}: {len(grid)} frequencies {grid[0]:g}-{grid[-1]:g} Hz, "
             f"directions: {', '.join(b.direction for b in result.branches)}"]
    if data["partial"]:
        lines.append(f"partial: {data['partial']}" + (" (no plot drawn)" if args.plot else ""))
    for jump in result.jumps:
        lines.append(f"jump ({jump.direction}) in {jump.coordinate}: {jump.f_from_hz:.1f} -> {jump.f_to_hz:.1f} Hz, "
                     f"amplitude/w {jump.amplitude_from:.4g} -> {jump.amplitude_to:.4g}")
    if not result.jumps:
        lines.append("no jumps detected")
    for name, bands in data.get("multivalued_bands", {}).items():
        if bands:
            lines.append(f"multi-valued in {name} (up and down sweeps differ): "
                         + ", ".join(f"{lo:.1f}-{hi:.1f} Hz" for lo, hi in bands))
    for branch in errors:
        lines.append(f"sweep {branch.direction} stopped early: {branch.error} ({len(branch.points)} points kept)")
    for key in ("out", "plot"):
        if key in data:
            lines.append(f"wrote {data[key]}")
    run.emit(data, "\n".join(lines))
    code = run.exit_code(data["partial"], data.get("out"), "frequencies")
    if code is not None:
        return code
    if errors:
        print(f"modelgen: error: {errors[0].error}; partial results kept", file=sys.stderr)
        return 1
    return 0


def cmd_loadshare(args) -> int:
    """``modelgen loadshare``: dynamic factors and load share of every mesh, cases I and II; returns the exit status.
    """
    from .analyses.loadshare import load_sharing
    from .measures import DYNAMIC_FACTOR_DEFINITION
    from .records.results import write_json, write_rows

    check_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    check_suffix(args.out, (".json", ".csv"), "--out")
    settings = _settings(args)
    try:
        freqs = [float(f) for f in args.fm.split(",")]
    except ValueError:
        raise ModelgenError(f"--fm needs comma-separated frequencies in Hz, got '{args.fm}'") from None
    cases = [c.strip() for c in args.cases.split(",")]
    result = load_sharing(args.model, cases, freqs, parse_assignments(args.assignments), args.parameter_file,
                          settings)
    partial = None
    if result.interrupted:
        done = len({(r.case, r.f_mesh_hz) for r in result.rows})
        partial = f"{result.interrupted}: {done} of {len(cases) * len(freqs)} (case, frequency) pairs done"
    kernel = result.models[0].kernel() if result.models else None
    rows = [asdict(r) for r in result.rows]
    run = _run(args, result.models)
    data = {"model": args.model, "partial": partial, "rows": rows, "provenance": run.provenance(kernel)}
    if args.out:
        if args.out.endswith(".csv"):
            write_rows(args.out, f"modelgen loadshare of {args.model}: one row per case, mesh frequency and mesh; "
                       f"{DYNAMIC_FACTOR_DEFINITION}", rows, partial, data["provenance"])
        else:
            write_json(data, args.out)
        data["out"] = args.out
    if args.plot and not partial:
        from .plots import plot_load_sharing

        data["plot"] = str(plot_load_sharing(result.simulations, args.plot))
    lines = [f"{'case':>4} {'f [Hz]':>8} {'mesh':>5} {'regime':>22} {'DF max':>8} {'static share':>13} "
             f"{'dynamic share mean (min-max)':>30}"]
    for r in result.rows:
        lines.append(f"{r.case:>4} {r.f_mesh_hz:8.1f} {r.mesh:>5} {r.regime:>22} "
                     f"{r.dynamic_factor_max:8.4f} {r.static_share:13.4f} "
                     f"{r.share_mean:12.4f} ({r.share_min:.4f}-{r.share_max:.4f})")
    lines.append(DYNAMIC_FACTOR_DEFINITION)
    if partial:
        lines.append(f"partial: {partial}")
    for key in ("out", "plot"):
        if key in data:
            lines.append(f"wrote {data[key]}")
    run.emit(data, "\n".join(lines))
    code = run.exit_code(partial, data.get("out"), "rows", resumable=False)
    return 0 if code is None else code


def _omega_range(args, model):
    import numpy as np

    if args.fmin is not None or args.fmax is not None:
        if args.fmin is None or args.fmax is None:
            raise ModelgenError("give both --fmin and --fmax")
        if args.fmin >= args.fmax:
            raise ModelgenError(f"fmin must be below fmax, got {args.fmin:g} >= {args.fmax:g}")
        return model.omega_from_hz(args.fmin), model.omega_from_hz(args.fmax)
    if args.omega_min is None or args.omega_max is None:
        raise ModelgenError("give --fmin/--fmax (Hz) or --omega-min/--omega-max")
    if not 0 < args.omega_min < args.omega_max or not np.isfinite(args.omega_max):
        raise ModelgenError(f"need 0 < omega-min < omega-max, got {args.omega_min:g}, {args.omega_max:g}")
    return args.omega_min, args.omega_max


def _response_lines(response, label: str, parameter: str | None = None, wording=None,
                    covered=None) -> list[str]:
    """The text of a branch; ``wording`` (:mod:`modelgen.wording`) fits it to the model (default: gear words),
    ``covered`` (:mod:`modelgen.coverage`) says how much of the range it traced."""
    from .wording import Wording

    wording = wording or Wording(gear=True, scaled=True, units={})
    first = next(iter(response.points[0].coordinates)) if response.points else "?"
    short = covered is not None and not covered.complete
    # a branch that ended as asked but short of the range: the next line says how short and why
    status = "partial coverage" if short and response.status == "completed" else response.status
    lines = [f"model {response.model}: {label}; {len(response.points)} points; {status}: {response.message}"]
    if short:
        lines.append(f"{covered.message}; {covered.remedy}")
    for e in response.events:
        where = (wording.frequency(e.f_hz, e.omega) if not parameter else
                 f"{parameter} = {wording.number(e.parameter, '.8g')} (Omega/omega_h = {wording.number(e.omega, '.8g')})")
        note = "" if e.located else (f" NOT LOCATED: the corrector failed inside its step, "
                                     f"between {e.bracket[0]:.6g} and {e.bracket[1]:.6g}")
        lines.append(f"{e.kind:>16} at {where}, {wording.per_length('amplitude', first)} = "
                     f"{wording.number(e.coordinates[first]['amplitude'], '.6g')}{note}")
    if not response.events:
        lines.append("no folds or bifurcations on this branch")
    if parameter is None and response.folds:
        bands = response.multivalued_bands()
        if wording.scaled:
            text = ", ".join(f"{lo:.2f}-{hi:.2f} Hz" for lo, hi in bands)
        else:
            to_omega = 2 * math.pi / response.omega_h
            text = ", ".join(f"Omega {lo * to_omega:.6g}-{hi * to_omega:.6g}" for lo, hi in bands)
        lines.append("multi-valued bands: " + (text or "none"))
    if response.max_error is not None:
        lines.append(_accuracy_line(response, wording))
    return lines


def _wording(args, model):
    from .wording import wording_for

    return wording_for(model.casadi, getattr(args, "digits", None))


def _neutral_units(wording, model, data: dict) -> None:
    """A model without meshes or scales: its coordinates are in its own units, not / L."""
    if not wording.scaled:
        units = {k: v for k, v in wording.units.items() if k in model.casadi.state_names}
        data["coordinates_unit"] = "the model's own units" + (f": {units}" if any(units.values()) else
                                                               " (dimensionless)")


def _accuracy_line(response, wording) -> str:
    """The branch's largest error estimate, where it is (in the model's words), and against the tolerance."""
    worst = max((e for e in (*response.points, *response.events) if e.error is not None),
                key=lambda e: e.error["error"])
    what = "orbit error (missing harmonics)" if response.harmonics else "orbit error (RK4, step doubling)"
    where = f"{worst.f_hz:.2f} Hz" if wording.scaled else f"Omega = {worst.omega:.4g}"
    line = f"accuracy: largest {what} {response.max_error:.2g} at {where}"
    if response.tolerance is not None:
        line += (f", within the tolerance {response.tolerance:g}" if response.within_tolerance else
                 f", NOT within the tolerance {response.tolerance:g}: "
                 + ("the harmonics reached their limit or the memory" if response.harmonics else
                    "the steps per period reached their limit or the memory"))
    return line


def cmd_shoot(args) -> int:
    """``modelgen shoot``: periodic solutions by shooting with continuation, Floquet multipliers, branch switching;
    returns the exit status.
    """
    from .analyses.shooting import shooting_response
    from .coverage import response_coverage
    from .records.results import response_data
    from .runner import continuation_partial
    from .solvers.shooting import check_shooting

    check_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    check_suffix(args.out, (".json",), "--out")
    check_suffix(args.resume, (".json",), "--resume")
    tol = _resolution(args, "steps_per_period", 200)
    check_shooting(args.steps_per_period, args.segments, args.nu)
    model = _model(args)
    run = _run(args, [model])
    stored = run.stored
    run.announce_build()
    lo, hi = _omega_range(args, model)
    direction = "down" if args.down else "up"
    # a resumed run goes on at the steps its file was traced with (where --tol had raised them)
    steps = int(stored.data.get("steps_per_period", args.steps_per_period)) if stored else args.steps_per_period
    responses = shooting_response(model, lo, hi, steps, args.segments, args.nu, args.ds,
                                  args.ds_max, args.max_steps, direction,
                                  switch=not args.no_switch, progress=run.progress, events=not args.fixed_steps,
                                  resume=run.continuation_branches(), tol=tol)
    run.end_line()
    main_response = responses[0]
    wording = _wording(args, model)
    data = response_data(main_response)
    steps = main_response.samples  # as --tol left them
    data["method"] = (f"shooting ({args.segments} segment(s), {steps} RK4 steps per period, "
                      + ("fixed steps" if args.fixed_steps else "steps restarted at every contact change")
                      + ") + pseudo-arclength continuation, monodromy multipliers")
    data["steps_per_period"], data["segments"] = steps, args.segments
    data["switched_branches"] = [response_data(r) for r in responses[1:]]
    data["partial"] = continuation_partial(responses)
    covered = response_coverage(main_response, lo, hi, direction, hz=wording.scaled)
    data["covered"] = covered.as_dict()
    _neutral_units(wording, model, data)
    data["provenance"] = run.provenance(model.kernel())
    run.write_continuation(data, responses)
    if args.plot and not data["partial"]:
        from .plots import plot_response

        coordinates = args.coordinates.split(",") if args.coordinates else None
        data["plot"] = str(plot_response(main_response, args.plot, coordinates, extra=responses[1:],
                                         wording=wording))
    lines = []
    for r in responses:
        lines += _response_lines(r, f"shooting, period {r.nu} T", wording=wording,
                                 covered=covered if r is main_response else None)
    if data["partial"]:
        lines.append(f"partial: {data['partial']}" + (" (no plot drawn)" if args.plot else ""))
    for key in ("out", "plot"):
        if key in data:
            lines.append(f"wrote {data[key]}")
    run.emit(data, "\n".join(lines))
    code = run.exit_code(data["partial"], data.get("out"), "points")
    if code is not None:
        return code
    failed = [r for r in responses if r.status in ("stalled", "newton-failed")]
    if failed:
        print(f"modelgen: error: continuation {failed[0].status}: {failed[0].message}; partial branch kept",
              file=sys.stderr)
        return 1
    return 0


def cmd_hb(args) -> int:
    """``modelgen hb``: frequency response by harmonic balance and arclength continuation; returns the exit status."""
    from .analyses.hb import frequency_response, parameter_response
    from .coverage import response_coverage
    from .records.results import response_data
    from .runner import continuation_partial
    from .solvers.hb import check_discretisation, default_samples

    check_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    check_suffix(args.out, (".json",), "--out")
    check_suffix(args.resume, (".json",), "--resume")
    tol = _resolution(args, "harmonics", 10)
    samples_default = args.samples is None  # then N follows H where --tol raises it
    args.samples = args.samples if args.samples is not None else default_samples(max(args.harmonics, 1))
    check_discretisation(args.harmonics, args.samples, args.nu)
    model = _model(args)
    run = _run(args, [model])
    stored = run.stored
    resume = run.continuation_branches()[0][1] if stored else None
    harmonics, samples = args.harmonics, None if samples_default else args.samples
    if stored:  # a resumed run goes on with the H and N its file was traced with (where --tol had raised H)
        harmonics, samples = int(stored.data.get("harmonics", harmonics)), stored.data.get("samples", samples)
    run.announce_build()
    if args.param:
        if args.pmin is None or args.pmax is None or args.fm is None:
            raise ModelgenError("--param needs --pmin, --pmax and --fm")
        response = parameter_response(model, args.param, args.pmin, args.pmax, model.omega_from_hz(args.fm),
                                      args.harmonics, args.samples, args.nu, args.ds or 0.03, args.ds_max or 0.03,
                                      args.max_steps, progress=run.progress, stability_method=args.stability,
                                      resume=resume)
    else:
        lo, hi = _omega_range(args, model)
        response = frequency_response(model, lo, hi, harmonics, samples, args.nu, args.ds, args.ds_max,
                                      args.max_steps, "down" if args.down else "up", progress=run.progress,
                                      stability_method=args.stability, resume=resume, tol=tol)
    run.end_line()
    wording = _wording(args, model)
    data = response_data(response)
    data["method"] = ("harmonic balance (Fourier integrals split at every contact change, exact quadrature of each "
                      "smooth piece) + pseudo-arclength continuation, Floquet multipliers from "
                      + ("the monodromy along the orbit" if args.stability == "monodromy" else "Hill's method"))
    data["partial"] = continuation_partial([response])
    covered = (response_coverage(response, args.pmin, args.pmax, "up") if response.parameter is not None else
               response_coverage(response, lo, hi, "down" if args.down else "up", hz=wording.scaled))
    data["covered"] = covered.as_dict()
    _neutral_units(wording, model, data)
    data["provenance"] = run.provenance(model.kernel())
    run.write_continuation(data, [response])
    coordinates = args.coordinates.split(",") if args.coordinates else None
    if args.plot and not data["partial"]:
        from .plots import plot_response

        sweep = None
        if args.overlay_sweep and not args.param:
            from .analyses.sweep import frequency_grid, sweep_frequencies

            f = [pt.f_hz for pt in response.points]
            sweep = sweep_frequencies(model, frequency_grid(min(f), max(f), df=args.overlay_sweep), "both")
        data["plot"] = str(plot_response(response, args.plot, coordinates, sweep=sweep, wording=wording))
    label = (f"harmonic balance H = {response.harmonics}, N = {response.samples}"
             + (f", nu = {response.nu}" if response.nu > 1 else ""))
    lines = _response_lines(response, label, args.param, wording, covered)
    if data["partial"]:
        lines.append(f"partial: {data['partial']}" + (" (no plot drawn)" if args.plot else ""))
    for key in ("out", "plot"):
        if key in data:
            lines.append(f"wrote {data[key]}")
    run.emit(data, "\n".join(lines))
    code = run.exit_code(data["partial"], data.get("out"), "points")
    if code is not None:
        return code
    if response.status in ("stalled", "newton-failed"):
        print(f"modelgen: error: continuation {response.status}: {response.message}; partial branch kept",
              file=sys.stderr)
        return 1
    return 0


def cmd_boundary(args) -> int:
    """``modelgen boundary``: fold and period-doubling curves in (frequency, parameter): where the jumps are; returns
    the exit status.
    """
    from .analyses.boundary import BoundaryResume, boundary
    from .records.results import boundary_data
    from .solvers.hb import check_discretisation, default_samples
    from .solvers.shooting import check_shooting

    check_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    check_suffix(args.out, (".json",), "--out")
    check_suffix(args.resume, (".json",), "--resume")
    check_discretisation(args.harmonics, default_samples(max(args.harmonics, 1)))
    check_shooting(args.steps_per_period, 1, 1)
    model = _model(args)
    run = _run(args, [model])
    stored = run.stored
    resume = BoundaryResume.from_record(stored.data.get("continuation"), str(stored.path)) if stored else None
    run.announce_build()
    lo, hi = _omega_range(args, model)
    result = boundary(model, args.param, args.pmin, args.pmax, lo, hi, args.method, args.harmonics,
                      args.steps_per_period, args.max_steps, progress=run.progress, resume=resume)
    run.end_line()
    wording = _wording(args, model)
    data = boundary_data(result)
    data["partial"] = result.partial
    data["provenance"] = run.provenance(model.kernel())
    run.write_json(data, result.resume_record())
    if args.plot and not result.partial:
        from .plots import plot_boundary

        data["plot"] = str(plot_boundary(result, args.plot, wording, model.scales()[0]))
    name = result.parameter
    at, span, band, short = _frequency_words(wording, model.scales()[0])
    method = (f"harmonic balance H = {args.harmonics}" if args.method == "hb" else
              f"shooting, {args.steps_per_period} RK4 steps per period")
    lines = [f"model {result.model}: boundary in (frequency, {name}) over {name} {result.value_min:g} to "
             f"{result.value_max:g}, from {name} = {result.start_value:g} ({method}; period doublings by shooting)"]
    if not result.curves:
        lines.append(f"no folds or period doublings at {name} = {result.start_value:g} in the frequency range")
    for number, curve in enumerate(result.curves, 1):
        q = [pt.value for pt in curve.points]
        f = [pt.f_hz for pt in curve.points]
        label = curve.kind + ("" if curve.period == 1 else f" (period-{curve.period} branch)")
        lines.append(f"{label} curve {number} (from {at(curve.start_hz)}): {len(curve.points)} points, "
                     f"{name} {min(q):.6g}-{max(q):.6g}, {span(min(f), max(f))}; {curve.status}")
        for turn in curve.turns:
            meaning = ("tip of the parametric-resonance tongue" if turn.kind != "cusp" else
                       "two fold curves meet: the multi-valued band is born or dies here" if curve.period == 1 else
                       "two folds of the period-doubled branch meet")
            note = "" if turn.located else " (NOT LOCATED, approximate)"
            lines.append(f"  {turn.kind} at {at(turn.f_hz)}, {name} = {turn.value:.6g}: {meaning}{note}")
    shown = data["bands"][:: max(1, (len(data["bands"]) - 1) // 8)]
    for entry in shown + ([data["bands"][-1]] if shown[-1] is not data["bands"][-1] else []):
        bands = ", ".join(band(lo, hi) for lo, hi in entry["multivalued_hz"]) or "none"
        doubling = ", ".join(band(lo, hi) for lo, hi in entry["period_doubling_hz"])
        second = ", ".join(short(f) for f in entry["period_two_folds_hz"])
        lines.append(f"  {name} = {entry['value']:.6g}: multi-valued {bands}"
                     + (f"; period-doubled {doubling}" if doubling else "")
                     + (f"; period-2 branch folds at {second}" if second else ""))
    if result.partial:
        lines.append(f"partial: {result.partial}" + (" (no plot drawn)" if args.plot else ""))
    for key in ("out", "plot"):
        if key in data:
            lines.append(f"wrote {data[key]}")
    run.emit(data, "\n".join(lines))
    code = run.exit_code(result.partial, data.get("out"), "curves and frequency responses")
    if code is not None:
        return code
    failed = [c for c in result.curves if c.status in ("stalled", "newton-failed")]
    if failed:
        print(f"modelgen: error: a {failed[0].kind} curve could not be continued ({failed[0].message}); "
              "what was traced is kept", file=sys.stderr)
        return 1
    return 0


def _frequency_words(wording, omega_h: float):
    """Formatters of mesh frequencies in Hz in the model's words: a point, an interval, a band in a list and a
    point in a list ("1620.4816 Hz", "1600.12-1650.40 Hz", "1600.12-1650.40", "1620.48" for a gear train;
    "Omega = 1.213079", "Omega 1.15201-1.21308", the same, "Omega 1.21308" for a model without scales)."""
    if wording.scaled:
        return ((lambda f: f"{f:.4f} Hz"), (lambda lo, hi: f"{lo:.2f}-{hi:.2f} Hz"),
                (lambda lo, hi: f"{lo:.2f}-{hi:.2f}"), (lambda f: f"{f:.2f}"))
    to_omega = 2 * math.pi / omega_h

    def span(lo: float, hi: float) -> str:
        return f"Omega {lo * to_omega:.6g}-{hi * to_omega:.6g}"

    return (lambda f: f"Omega = {f * to_omega:.7g}"), span, span, (lambda f: f"Omega {f * to_omega:.6g}")


def cmd_map(args) -> int:
    """``modelgen map``: parameter map on Dask: bands, folds, dynamic factors over a grid of parameters; returns the
    exit status.
    """
    from .analyses.maps import MapSettings, dashboard_link, parameter_map, parse_grid, stored_records
    from .analyses.model_payload import payload_for

    check_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    check_suffix(args.out, (".nc",), "--out")
    check_suffix(args.csv, (".csv",), "--csv")
    axes = [parse_grid(text) for text in args.grid]
    if args.plot and len(axes) > 2:
        raise ModelgenError("--plot draws maps of one or two grid axes")
    settings = MapSettings(args.fmin, args.fmax, args.method, args.harmonics, args.steps_per_period, args.df)
    # the model's files are read once, here: the tasks carry them to workers that do not share this directory
    payload = payload_for(args.model, args.parameter_file)
    overrides = parse_assignments(args.assignments)
    model = payload.model(overrides)  # the grid's values are the tasks' own; recorded at the command's values
    run = _run(args, [model])
    if args.resume and not args.resume.endswith(".nc") and Path(args.resume).is_file():
        run.stored  # another command's result: say whose it is
    check_suffix(args.resume, (".nc",), "--resume")
    stored = run.stored
    progress = run.bar("map", describe=lambda value: "grid points done")

    def dashboard(client) -> None:
        link = dashboard_link(client)
        if link and progress.enabled:
            sys.stderr.write(f"[modelgen] Dask dashboard: {link}\n")

    result = parameter_map(args.model, axes, settings, overrides, args.parameter_file, args.workers,
                           args.scheduler, progress=progress, payload=payload,
                           resume=stored_records(args.resume, axes, settings) if stored else (),
                           submitted=dashboard)
    if result.interrupted:
        run.end_line()
    provenance = run.provenance(None if args.scheduler else model.kernel())
    if args.scheduler:
        provenance["numerics"] = result.numerics()
    data = {"model": result.model, "method": settings.method, "workers": result.workers, "seconds": result.seconds,
            "partial": result.partial, "axes": {a.name: list(a.values) for a in axes},
            "points": [{**{a.name: a.values[i] for a, i in zip(axes, r["index"])},
                        **{k: v for k, v in r.items() if k != "index"}} for r in result.records],
            "provenance": provenance}
    if run.destination:
        data["out"] = str(result.write_netcdf(run.destination, provenance))
    if args.csv:
        data["csv"] = str(result.write_csv(args.csv, provenance))
    if args.plot and not result.partial:
        from .plots import plot_map

        data["plot"] = str(plot_map(result, args.plot))
    names = " x ".join(f"{a.name} ({len(a.values)})" for a in axes)
    lines = [f"model {result.model}: map over {names}, {len(result.records)} tasks by {settings.method} on "
             f"{result.workers} worker(s), {result.seconds:.1f} s"
             + (f" ({result.resumed} of them kept from {args.resume})" if result.resumed else "")]
    if result.partial:
        lines.append(f"partial: {result.partial}" + (" (no plot drawn)" if args.plot else ""))
    for worker, ready in (provenance["numerics"].get("prepared", {}) if args.scheduler else {}).items():
        # a fresh worker's first task derives and compiles the model; the others load it from the worker's cache
        others = (f", at most {ready['others_max_s']:.3f} s on the other {ready['tasks'] - 1}"
                  if ready["tasks"] > 1 else "")
        lines.append(f"  worker {worker} ({ready['backend']}): {ready['tasks']} task(s); model ready in "
                     f"{ready['slowest_s']:.2f} s on the slowest{others}")
    for point in data["points"]:
        where = ", ".join(f"{a.name} = {point[a.name]:.6g}" for a in axes)
        if point["status"] == "not run":
            lines.append(f"  {where}: not run ({point['error']})")
            continue
        if point["status"] != "ok":
            lines.append(f"  {where}: FAILED: {point['error']}")
            continue
        bands = ", ".join(f"{lo:.1f}-{hi:.1f}" for lo, hi in point["bands_hz"]) or "none"
        factors = ", ".join(f"{m} {v:.3g}" for m, v in point["dynamic_factor"].items())
        lines.append(f"  {where}: multi-valued {bands}; dynamic factor {factors}")
    for key in ("out", "csv", "plot"):
        if key in data:
            lines.append(f"wrote {data[key]}")
    run.emit(data, "\n".join(lines))
    code = run.exit_code(result.partial, data.get("out") or data.get("csv"), "grid points",
                         resumable="out" in data or not data.get("csv"))
    if code is not None:
        return code
    if result.failed:
        print(f"modelgen: error: {len(result.failed)} of {len(result.records)} tasks failed (listed above); "
              "the others are kept", file=sys.stderr)
        return 1
    return 0


def cmd_rerun(args) -> int:
    """``modelgen rerun``: re-run the command that made a result file and say whether it reproduces; returns the exit
    status.
    """
    from .records.rerun import rerun

    report = rerun(args.file, args.rtol, args.atol)
    print("\n".join(report.lines))
    return 0 if report.reproduces else 1


COMMANDS = {
    "models": cmd_models, "params": cmd_params, "derive": cmd_derive, "modes": cmd_modes,
    "static": cmd_static, "codegen": cmd_codegen, "export": cmd_export, "report": cmd_report,
    "simulate": cmd_simulate, "sweep": cmd_sweep, "loadshare": cmd_loadshare, "hb": cmd_hb,
    "shoot": cmd_shoot, "boundary": cmd_boundary, "map": cmd_map, "rerun": cmd_rerun, "mesh": cmd_mesh,
}

# commands whose finished points a signal does not lose (see modelgen.process.interrupt)
KEEPING = ("sweep", "hb", "shoot", "loadshare", "map", "boundary")


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: the process's arguments), run the verb and return its exit status; bad input is one
    line on stderr.
    """
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv
    from .process.timings import WATCH, text as timings_text

    WATCH.reset()
    try:
        if args.command in KEEPING:
            with interrupt.handling():
                return COMMANDS[args.command](args)
        return COMMANDS[args.command](args)
    except ModelgenError as exc:
        print(f"modelgen: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"modelgen: interrupted by {interrupt.signal_name(signum)} before anything finished was written",
              file=sys.stderr)
        return interrupt.exit_code(signum)
    except BrokenPipeError:  # output piped into head, grep -m...: not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # last resort: one line, traceback only on request
        if os.environ.get("MODELGEN_DEBUG"):
            raise
        print(f"modelgen: internal error: {type(exc).__name__}: {exc} (set MODELGEN_DEBUG=1 for a traceback)",
              file=sys.stderr)
        return 3
    finally:
        if getattr(args, "verbose", False):
            print(f"[modelgen] {timings_text(WATCH.snapshot())}", file=sys.stderr)


def run() -> None:
    """The ``modelgen`` command: :func:`main` as the whole of a process."""
    from .process import timings

    timings.COUNT_STARTUP = True
    code = main()
    # Objects in the permanent generation are not traversed by the collections at interpreter exit, which took
    # 15 of the 22 ms a command spent exiting (their memory goes with the process, their finalisers are not
    # needed: files are closed and temporary directories removed before main returns)
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    run()
