"""``itd-pin design``: search a family of hand-held robots for the designs that meet a target
(NSGA-II, the population on Dask), and ``itd-pin design sensing``: the sensing a robot needs
(docs/DESIGN.md)."""

from __future__ import annotations

import argparse

from itd_pin.cli._common import number, output_option, wrote
from itd_pin.cli._robot import hand_held_entry, robot_options
from itd_pin.exceptions import InvalidInputError

NAME = "design"
HELP = "design for a target: search a robot family (or, 'design sensing', the sensing)"
FAMILY_NAMES = ("itd-hexapod", "gough-stewart", "delta")
"""The families shipped (the library's registry is the authority: ``design.FAMILIES``)."""
SENSING_KEYS = {"imu": "imu", "rate": "tracker_rate_hz", "latency": "tracker_latency_s",
                "noise": "tracker_noise_m", "orientation_noise": "tracker_orientation_noise_rad",
                "dropout": "tracker_dropout"}  # fmt: skip
"""``--sensing``'s keys and the :class:`~itd_pin.design.sensing.Sensing` fields they set: the
IMU grade, the tracker's rate [Hz], latency [s], position σ [m], orientation σ [rad] and
dropout probability (each field's own name is accepted too)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The search's and the sensing map's options."""
    p.add_argument("mode", nargs="?", choices=("search", "sensing"), default="search",
                   help="search (default): a family's designs; sensing: a robot's "
                   "sensing map")  # fmt: skip
    p.add_argument("--family", help=f"the family searched: {', '.join(FAMILY_NAMES)}")
    p.add_argument("--target", default="", metavar="K=V,...",
                   help="what is asked, as Target fields: e.g. attenuation_db=15,"
                   "side_load_N=0.25,workspace_radius_m=0.002 (default: Target())")  # fmt: skip
    p.add_argument("--sensing", default="ideal", metavar="ideal|K=V,...",
                   help="the target's base sensing: ideal (default: the base measured exactly, "
                   "one sample late) or an IMU + tracker through the estimator, e.g. "
                   "imu=consumer,rate=60,latency=0.02,noise=5e-5; keys: "
                   + ", ".join(SENSING_KEYS))  # fmt: skip
    p.add_argument("--bounds", default="", metavar="NAME=LO:HI,...",
                   help="narrow the family's box on some parameters [their units]")  # fmt: skip
    p.add_argument("--budget", type=number(int, lo=1, hi=10**7), default=2000,
                   help="design evaluations allowed")  # fmt: skip
    p.add_argument("--seed", type=number(int, lo=0, hi=2**32 - 1), default=0, help="seed")
    p.add_argument("--population", type=number(int, lo=2, hi=10**5), default=None,
                   help="NSGA-II's population (default: a tenth of the budget, 8-100)")  # fmt: skip
    p.add_argument("--resimulate", type=number(int, lo=0, hi=100), default=3,
                   help="Pareto designs re-simulated on the realistic plant")  # fmt: skip
    p.add_argument("--workers", type=number(int, lo=1, hi=1024), default=None,
                   help="the local Dask cluster's workers (default: one per core)")  # fmt: skip
    p.add_argument("--dask-scheduler", metavar="ADDRESS",
                   help="evaluate on this Dask scheduler (default: a local cluster)")  # fmt: skip
    p.add_argument("--serial", action="store_true", help="evaluate in this process")
    output_option(p, "--out", "dir", "output folder", default="out/design")
    output_option(p, "--json", "json", "also write designs.json (or the sensing map) to PATH",
                  allow_stdout=True)  # fmt: skip
    p.add_argument("--rates", default="60,100,200,500", metavar="HZ,...",
                   help="sensing: tracker rates [Hz]")  # fmt: skip
    p.add_argument("--latencies", default="0.005,0.01,0.02", metavar="S,...",
                   help="sensing: tracker latencies [s]")  # fmt: skip
    p.add_argument("--noises", default="5e-5", metavar="M,...",
                   help="sensing: tracker position sigmas [m]")  # fmt: skip
    p.add_argument("--grades", default="consumer,tactical", help="sensing: IMU grades")
    p.add_argument("--target-db", type=number(unit="dB"), default=15.0,
                   help="sensing: the attenuation asked for [dB]")  # fmt: skip
    p.add_argument("--band", default="6,12", metavar="LO,HI", help="sensing: the band [Hz]")
    p.add_argument("--duration", type=number(lo=0.1, hi=60, unit="s"), default=2.0,
                   help="sensing: each estimator run [s]")  # fmt: skip
    robot_options(p)
    p.set_defaults(_mode_defaults={d: p.get_default(d) for d in (*SEARCH_ONLY, *SENSING_ONLY)})


def _pairs(text: str, flag: str) -> dict[str, str]:
    out = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise InvalidInputError(flag, f"expected NAME=VALUE items, got {item!r}")
        if key.strip() in out:
            raise InvalidInputError(flag, f"{key.strip()} given twice")
        out[key.strip()] = value.strip()
    return out


def _float(text: str, flag: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InvalidInputError(flag, f"{what}: expected a number, got {text!r}") from None


def _sensing_option(text: str):
    """The ``Target.sensing`` of ``--sensing``: ``ideal`` (``None``) or ``KEY=VALUE`` items
    (:data:`SENSING_KEYS`) validated by :class:`~itd_pin.design.sensing.Sensing` itself."""
    from itd_pin.design.sensing import Sensing

    if text.strip() == "ideal":
        return None
    names = {**SENSING_KEYS, **{v: v for v in SENSING_KEYS.values()}}
    kwargs = {}
    for key, value in _pairs(text, "--sensing").items():
        if key not in names:
            raise InvalidInputError(
                "--sensing", f"no sensing key {key!r}: expected ideal or one of "
                f"{', '.join(SENSING_KEYS)}"
            )  # fmt: skip
        kwargs[names[key]] = value if names[key] == "imu" else _float(value, "--sensing", key)
    if not kwargs:
        raise InvalidInputError("--sensing", "expected ideal or KEY=VALUE items")
    try:
        return Sensing(**kwargs)
    except InvalidInputError as exc:  # the field's name in the flag's words
        key = {v: k for k, v in SENSING_KEYS.items()}.get(exc.argument, exc.argument)
        raise InvalidInputError("--sensing", f"{key}: {exc.message}") from None


def _target(text: str, sensing: str = "ideal"):
    """The ``Target`` of ``--target`` (its fields by name; numbers, ``a:b`` pairs) and
    ``--sensing``."""
    import dataclasses

    from itd_pin.design import Target

    fields = {f.name for f in dataclasses.fields(Target)} - {"sensing"}
    kwargs = {"sensing": _sensing_option(sensing)}
    for key, value in _pairs(text, "--target").items():
        if key not in fields:
            raise InvalidInputError(
                "--target", f"no target field {key!r}: expected one of {sorted(fields)}"
            )
        if key == "activity":
            kwargs[key] = value
        elif ":" in value:
            kwargs[key] = tuple(_float(v, "--target", key) for v in value.split(":"))
        elif key == "load_seed":
            kwargs[key] = int(_float(value, "--target", key))
        else:
            kwargs[key] = _float(value, "--target", key)
    try:
        return Target(**kwargs)
    except InvalidInputError as exc:
        raise InvalidInputError("--target", f"{exc.argument}: {exc.message}") from None


def _family(args: argparse.Namespace):
    from itd_pin.design import family

    if not args.family:
        raise InvalidInputError("--family", f"required: one of {', '.join(FAMILY_NAMES)}")
    fam = family(args.family)
    bounds = _pairs(args.bounds, "--bounds")
    if not bounds:
        return fam
    names = [p.name for p in fam.parameters]
    lo, hi = fam.bounds()
    for key, value in bounds.items():
        if key not in names:
            raise InvalidInputError("--bounds", f"{fam.name} has no parameter {key!r}: {names}")
        a, colon, b = value.partition(":")
        if not colon:
            raise InvalidInputError("--bounds", f"{key}: expected LO:HI, got {value!r}")
        k = names.index(key)
        lo[k], hi[k] = _float(a, "--bounds", key), _float(b, "--bounds", key)
    try:
        return fam.with_bounds(lo, hi)
    except InvalidInputError as exc:
        raise InvalidInputError("--bounds", exc.message) from None


SEARCH_ONLY = ("family", "target", "sensing", "bounds", "budget", "population", "resimulate")
"""The options only a search reads (their ``argparse`` names)."""
SENSING_ONLY = ("rates", "latencies", "noises", "grades", "target_db", "band", "duration", "robot",
                "actuated", "root", "tool_frame", "task_axes", "spherical_named")  # fmt: skip
"""The options only the sensing map reads."""


def _refuse_the_other_modes_options(args: argparse.Namespace) -> None:
    """An option the chosen mode would ignore, given: a one-line error naming it."""
    other = SENSING_ONLY if args.mode == "search" else SEARCH_ONLY
    defaults = getattr(args, "_mode_defaults", {})
    for dest in other:
        if dest in defaults and getattr(args, dest) != defaults[dest]:
            flag = "--" + dest.replace("_", "-")
            mode = "design sensing" if args.mode == "sensing" else "a design search"
            raise InvalidInputError(flag, f"does not apply to {mode} (it would be ignored)")


def run(args: argparse.Namespace) -> int:
    """A search and its report, or the sensing map."""
    _refuse_the_other_modes_options(args)
    return _sensing(args) if args.mode == "sensing" else _search(args)


def _executor(args: argparse.Namespace):
    if args.serial:
        return "serial"
    if args.dask_scheduler:
        from itd_pin.cli._study import dask_client

        return dask_client(args.dask_scheduler)
    return None


def _search(args: argparse.Namespace) -> int:
    import sys

    from tqdm import tqdm

    from itd_pin.design.report import write_report
    from itd_pin.design.search import UnmeetableTargetError, search

    # the tracker's run-time checks (its rate against the IMU's, its latency against the run)
    args._argument_flags = {"tracker_rate": "--sensing", "tracker_latency": "--sensing"}
    fam, target = _family(args), _target(args.target, args.sensing)
    scheduler = _executor(args)
    try:
        with tqdm(total=args.budget, desc="designs", unit="eval", leave=False,
                  disable=not sys.stderr.isatty()) as bar:  # fmt: skip
            result = search(fam, target, args.budget, args.seed, scheduler=scheduler,
                            progress=lambda done, _b: bar.update(done - bar.n),
                            population=args.population, workers=args.workers)  # fmt: skip
        if not result.any_feasible:
            raise UnmeetableTargetError(result)
        doc = write_report(result, args.out, args.json, args.resimulate,
                           executor=scheduler if scheduler is not None else "process")  # fmt: skip
    finally:
        if scheduler is not None and not isinstance(scheduler, str):
            scheduler.close()
    from itd_pin.design.report import confirmed_better

    print(f"{fam.name}: {len(result.evaluations)} designs in {result.generations} generations, "
          f"{len(doc['designs'])} on the Pareto front")  # fmt: skip

    unit = fam.force_unit  # the actuators' force unit: N m for the Delta's motors

    def sim_text(s):
        if not s:
            return ""
        p = s["predicted"]
        return (f"; realistic plant: predicted {p['attenuation_db']:.2f} dB, "
                f"{p['peak_force_N']:.3f} {unit}, re-simulated {s['attenuation_db']:.2f} dB, "
                f"{s['peak_force_N']:.3f} {unit}")  # fmt: skip

    base = doc["baseline"]
    c = base["criteria"]
    print(f"  default: {c['attenuation_db']:.1f} dB, {c['peak_force_N']:.3g} {unit}, "
          f"{c['moving_mass_kg']:.3g} kg{sim_text(base['resimulated'])}")  # fmt: skip
    for d in doc["designs"]:
        c, s = d["criteria"], d["resimulated"]
        held = confirmed_better(d, base) if s else []
        beats = (f"; beats the default on {', '.join(held)}" if d["constraints_met"]
                 and len(held) >= 2 else "")  # fmt: skip
        print(f"  #{d['index']}: {c['attenuation_db']:.1f} dB, {c['peak_force_N']:.3g} {unit}, "
              f"{c['moving_mass_kg']:.3g} kg{sim_text(s)}{beats}")  # fmt: skip
    wrote(f"{args.out}/designs.json, pareto.png, report.md, urdf/")
    return 0


def _list(text: str, flag: str, kind=float) -> list:
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise InvalidInputError(flag, "expected at least one value")
    return [kind(s) if kind is str else _float(s, flag, "value") for s in items]


def _sensing(args: argparse.Namespace) -> int:
    from itd_pin._io import write_json_atomic, write_text_atomic
    from itd_pin.design.sensing import sensing_map

    args._argument_flags = {"grades": "--grades", "rates": "--rates", "latencies": "--latencies",
                            "noises": "--noises", "band_hz": "--band", "target_db": "--target-db",
                            "imu": "--grades", "tracker_rate_hz": "--rates",
                            "tracker_latency_s": "--latencies", "tracker_noise_m": "--noises",
                            "tracker_rate": "--rates", "tracker_latency": "--latencies",
                            "duration_s": "--duration"}  # fmt: skip
    entry = hand_held_entry(args, "design sensing (the tool's error as the hand moves)")
    robot = entry.system()
    band = _list(args.band, "--band")
    if len(band) != 2:
        raise InvalidInputError("--band", f"expected LO,HI [Hz], got {args.band!r}")
    scheduler = _executor(args)
    try:
        m = sensing_map(
            robot, _list(args.rates, "--rates"), _list(args.latencies, "--latencies"),
            _list(args.noises, "--noises"), _list(args.grades, "--grades", str), args.target_db,
            band, duration_s=args.duration, seed=args.seed,
            executor=scheduler if scheduler is not None else "process",
        )  # fmt: skip
    finally:
        if scheduler is not None and not isinstance(scheduler, str):
            scheduler.close()
    doc = m.as_dict()
    write_json_atomic(f"{args.out}/sensing_map.json", doc)
    write_text_atomic(f"{args.out}/sensing_map.md", _sensing_text(doc))
    if args.json:
        write_json_atomic(args.json, doc)
    print(doc["requirement"])
    wrote(f"{args.out}/sensing_map.json, sensing_map.md")
    return 0


def _sensing_text(doc: dict) -> str:
    lines = ["# Sensing map", "", doc["requirement"] + ".", "",
             f"The hand: {doc['hand_rms_m'] * 1e6:.0f} µm RMS ({doc['settings']['motion']}).", "",
             "| IMU | tracker rate [Hz] | latency [ms] | σ [mm] | attenuation [dB] | "
             "broadband RMS [µm] | meets |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for c in doc["cells"]:
        lines.append(f"| {c['imu']} | {c['tracker_rate_hz']:g} | {c['tracker_latency_s'] * 1e3:g} "
                     f"| {c['tracker_noise_m'] * 1e3:g} | {c['attenuation_db']:.1f} | "
                     f"{c['broadband_rms_m'] * 1e6:.1f} | {'yes' if c['meets'] else 'no'} "
                     "|")  # fmt: skip
    return "\n".join(lines) + "\n"
