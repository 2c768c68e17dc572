"""``capsule simulate``: one simulation, or a batch of JSON lines (paper, Eq. 16).

Examples::

    capsule simulate --omega 1.3 --json
    capsule simulate --friction stribeck --delta 2 --solver smoothed --json
    capsule simulate --batch cases.jsonl --json      # one JSON result line per input line
    capsule simulate --omega 1.7 --plot history.pdf  # X(tau), V(tau)
    capsule simulate --omega 1.5 --periods 4 --csv run.csv --samples-per-period 100 \\
        --noise 1e-3 --seed 1                        # a synthetic record for capsule identify

Batch lines are JSON objects with the keys of the flags (``mu``, ``beta``, ``omega``,
``friction``, ``delta``, ``solver``, ``eta``, ``k``, ``alpha0``, ``v0``, plus ``x0``,
``periods``, ``steady_state``); keys a line leaves out take the values of the flags.
Each result line carries ``line`` (1-based); a bad line (not UTF-8, not JSON, unknown key,
value out of range, blank) yields ``{"line": N, "error": ...}`` and the other lines still
run. Lines end at ``\\n`` only (a form feed or U+2028 inside a line never shifts the
numbers of the lines after it); a UTF-8 byte order mark is accepted; a file with a NUL
byte near its start is refused whole (a binary file). ``--batch -`` reads standard input
line by line and prints each result as soon as it is computed. The exit status is 1 if
any line failed. Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import codecs
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from capsule.model import add_friction_arguments, all_law_parameters, friction_values
from capsule.parameters import PERIOD_LIMIT
from capsule.progress import running, step

BATCH_KEYS = (
    "beta",
    "omega",
    "friction",
    *all_law_parameters(),
    "solver",
    "eta",
    "k",
    "alpha0",
    "v0",
    "x0",
    "periods",
    "steady_state",
    "allow_lift_off",
    "restitution",
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate the capsule (exact stick-slip or the paper's smoothed law): Xp, Vp, regime",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--beta", type=float, default=0.3, help="mass ratio m/M (default 0.3)")
    p.add_argument("--omega", type=float, default=1.7, help="rotor speed Omega (default 1.7)")
    add_friction_arguments(p)
    p.add_argument("--solver", choices=("exact", "smoothed"), default="exact")
    p.add_argument("--eta", type=float, default=1e4, help="smoothing steepness (default 1e4)")
    p.add_argument("--k", type=int, default=5, help="measured period index (Eq. 16, default 5)")
    p.add_argument("--periods", type=int, default=None, help="periods integrated (default k+1)")
    p.add_argument(
        "--max-periods",
        type=int,
        default=PERIOD_LIMIT,
        help=f"refuse to integrate more periods (default {PERIOD_LIMIT}); raise it explicitly "
        "for longer runs",
    )
    p.add_argument("--alpha0", type=float, default=0.0, help="initial rotor angle [rad]")
    p.add_argument("--v0", type=float, default=0.0, help="initial velocity V(0)")
    p.add_argument("--x0", type=float, default=0.0, help="initial position X(0)")
    p.add_argument(
        "--steady-state",
        action="store_true",
        help="also compute the periodic steady state (fixed point of the period map)",
    )
    p.add_argument(
        "--allow-lift-off",
        action="store_true",
        help="above Omegamax let the box fly and land (regime hopping) instead of stopping at "
        "lift-off; adds flight_fraction, max_hop_height, landing_loss_per_period",
    )
    p.add_argument(
        "--restitution",
        type=float,
        default=0.0,
        help="restitution e of the landings, 0 <= e <= 1 (default 0, plastic)",
    )
    p.add_argument("--json", action="store_true", help="print JSON (one object per line)")
    p.add_argument("--plot", metavar="FILE", help="save the time history X(tau), V(tau)")
    p.add_argument("--batch", metavar="FILE", help="JSON lines of parameter sets ('-' = stdin)")
    p.add_argument(
        "--rotor", metavar="FILE.nc", help="drive the rotor by a program (a capsule ocp --out file)"
    )
    p.add_argument(
        "--csv",
        metavar="FILE",
        help="write a synthetic record tau, X, alpha (with # lines of parameters and version) "
        "for capsule identify",
    )
    p.add_argument(
        "--samples-per-period",
        type=int,
        default=100,
        help="samples per rotor period in --csv (default 100)",
    )
    p.add_argument(
        "--noise", type=float, default=0.0, help="standard deviation of noise on X in --csv"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the --csv noise (default 0)")
    p.set_defaults(handler=_simulate)


def _case_from(values: dict[str, Any]):
    """``(Parameters, simulate kwargs)`` from flag-like values (validated)."""
    from capsule.parameters import ParameterError, Parameters

    friction = str(values.get("friction") or "coulomb").lower()
    law_kwargs = friction_values(friction, values)
    params = Parameters(
        beta=values["beta"],
        omega=values["omega"],
        friction=friction,
        **law_kwargs,
        eta=values["eta"],
        alpha0=values["alpha0"],
        v0=values["v0"],
        x0=values["x0"],
    )
    solver = values["solver"]
    if solver not in ("exact", "smoothed"):
        raise ParameterError(f"solver must be exact or smoothed, got {solver!r}")
    for name in ("k", "periods"):
        value = values.get(name)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise ParameterError(f"{name} must be an integer, got {value!r}")
    steady = values.get("steady_state", False)
    if not isinstance(steady, bool):
        raise ParameterError(f"steady_state must be true or false, got {steady!r}")
    allow_lift_off = values.get("allow_lift_off", False)
    if not isinstance(allow_lift_off, bool):
        raise ParameterError(f"allow_lift_off must be true or false, got {allow_lift_off!r}")
    kwargs = {
        "allow_lift_off": allow_lift_off,
        "restitution": values.get("restitution", 0.0),
        "solver": solver,
        "k": values["k"],
        "periods": values.get("periods"),
        "steady_state": steady,
        "max_periods": values.get("max_periods", PERIOD_LIMIT),
    }
    return params, kwargs


def _run_case(
    values: dict[str, Any], record: bool = False, rotor: Any = None
) -> tuple[dict[str, Any], Any]:
    from capsule.provenance import provenance
    from capsule.simulation import simulate

    params, kwargs = _case_from(values)
    with running("simulate"):
        result = simulate(params, record=record, rotor=rotor, **kwargs)
    data = result.as_dict()
    if kwargs["steady_state"]:
        from capsule.steady_state import floquet_multiplier_of

        data["floquet_multiplier"] = floquet_multiplier_of(result)
    data["provenance"] = provenance()
    return data, result


def _flag_values(args: argparse.Namespace) -> dict[str, Any]:
    values = {key: getattr(args, key) for key in BATCH_KEYS}
    values["max_periods"] = args.max_periods  # a command-line limit, not a batch key
    return values


def _simulate(args: argparse.Namespace) -> int:
    from capsule.cli import CommandError, to_json

    if args.batch:
        for option in ("plot", "csv", "rotor"):
            if getattr(args, option):
                raise CommandError(f"--{option} cannot be combined with --batch")
        return _batch(args)
    if args.plot:
        from capsule.outputs import FIGURE_SUFFIXES, check_output_path

        plot = check_output_path(args.plot, "--plot", suffixes=FIGURE_SUFFIXES)  # before the run
    record_csv = _check_record_options(args)
    rotor = None
    if args.rotor:
        from capsule.identification import read_rotor_program

        rotor = read_rotor_program(args.rotor)
    data, result = _run_case(_flag_values(args), record=bool(args.plot or args.csv), rotor=rotor)
    if record_csv is not None:
        if not result.merit_valid:
            raise CommandError(f"--csv: no record written: {result.message}")
        from capsule.identification import write_record_csv

        write_record_csv(record_csv, result, args.samples_per_period, args.noise, args.seed)
        print(f"capsule simulate: wrote {args.csv}", file=sys.stderr)
    if args.plot:
        from capsule.figures import save_figure, time_history_figure

        save_figure(time_history_figure([result]), plot)
        print(f"capsule simulate: wrote {args.plot}", file=sys.stderr)
    if args.json:
        print(to_json(data))
    else:
        from capsule.results import text_lines

        print(
            "\n".join(
                text_lines({k: v for k, v in data.items() if k not in ("parameters", "provenance")})
            )
        )
    return 0 if result.success else 1


def _check_record_options(args: argparse.Namespace):
    """The ``--csv`` path (checked before the run) or None; its options' ranges."""
    from capsule.cli import CommandError

    if not args.csv:
        return None
    from capsule.outputs import check_output_path
    from capsule.simulation import SAMPLES_LIMIT

    if not 2 <= args.samples_per_period <= SAMPLES_LIMIT:
        raise CommandError(
            f"--samples-per-period must be an integer from 2 to {SAMPLES_LIMIT}, "
            f"got {args.samples_per_period}"
        )
    if not (args.noise >= 0.0 and args.noise < float("inf")):
        raise CommandError(f"--noise must satisfy 0 <= --noise, got {args.noise}")
    if args.seed < 0:
        raise CommandError(f"--seed must be an integer >= 0, got {args.seed}")
    return check_output_path(args.csv, "--csv")


def _batch(args: argparse.Namespace) -> int:
    from capsule.cli import CommandError, to_json

    if args.batch == "-":
        where = "--batch - (standard input)"
        if sys.stdin is None:  # started with standard input closed
            raise CommandError(f"{where} is closed; expected one JSON object per line")
        # Line by line as it arrives: a producer writing one case at a time gets each
        # result before it sends the next (a pipe, not a file read to its end first).
        lines = _numbered_lines(sys.stdin.buffer)
        total = None  # not known before the end of the input
    else:
        path = Path(args.batch)
        where = f"--batch {args.batch}"
        if path.is_dir():
            raise CommandError(f"{where} is a directory; expected a file of JSON lines")
        if not path.exists():
            raise CommandError(f"{where}: no such file")
        data = path.read_bytes()
        # A binary file, not JSON lines with one damaged byte: a NUL byte near the start
        # (git's and grep's test for binary files); a NUL further on fails its line only.
        if b"\x00" in data[:BINARY_PROBE_BYTES]:
            raise CommandError(
                f"{where} is not UTF-8 text (a binary file: it holds NUL bytes); "
                "expected one JSON object per line"
            )
        pieces = _split_on_newline(data)
        lines = _numbered_lines(pieces)
        total = len(pieces)
    defaults = _flag_values(args)
    failed = 0
    count = 0
    for number, raw in lines:
        count = number
        try:
            values = _parse_line(_decode_line(raw), number, defaults)
            data, result = _run_case(values)
            if not result.success:
                failed += 1
        except (ValueError, TypeError, KeyError) as error:
            failed += 1
            data = _error_record(number, str(error))
        except Exception as error:  # any other fault in one line must not stop the others
            failed += 1
            data = _error_record(number, f"{type(error).__name__}: {error}")
        print(to_json({"line": number, **data}), flush=True)
        done = f"{number}/{total}" if total is not None else f"{number} line(s)"
        step(f"simulate: {done} done" + (f" ({failed} failed)" if failed else ""))
    if count == 0:
        raise CommandError(f"{where} is empty; expected one JSON object per line")
    return 1 if failed else 0


BINARY_PROBE_BYTES = 8000
"""A batch file with a NUL byte among its first bytes is refused whole (binary)."""


def _split_on_newline(data: bytes) -> list[bytes]:
    """``data`` cut after each ``\\n`` only (``bytes.splitlines`` also cuts at ``\\r``)."""
    pieces = data.split(b"\n")
    lines = [piece + b"\n" for piece in pieces[:-1]]
    return [*lines, pieces[-1]] if pieces[-1] else lines


def _numbered_lines(source) -> Iterator[tuple[int, bytes]]:
    """``(number, line)`` of the lines of ``source`` (an iterable of bytes lines cut at
    ``\\n``), 1-based, with the line end and a UTF-8 byte order mark on line 1 removed.

    Lines are cut at ``\\n`` only: a form feed, a lone ``\\r`` or U+2028 inside a line
    is part of that line, so it never shifts the later line numbers.
    A file ending without ``\\n`` still has its last line.
    """
    for number, raw in enumerate(source, start=1):
        if number == 1 and raw.startswith(codecs.BOM_UTF8):
            raw = raw[len(codecs.BOM_UTF8) :]
        if raw.endswith(b"\n"):
            raw = raw[:-1]
        if raw.endswith(b"\r"):  # CRLF line ends
            raw = raw[:-1]
        yield number, raw


def _decode_line(raw: bytes) -> str:
    """One line as text; a byte that is not UTF-8 fails this line only."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ValueError(
            f"not UTF-8 text (byte {error.start + 1} of the line is {raw[error.start]:#04x})"
        ) from None
    if "\x00" in text:
        raise ValueError("holds a NUL byte; expected a JSON object")
    return text


def _error_record(number: int, message: str) -> dict[str, Any]:
    text = f"line {number}: {message}"
    return {
        "error": text,
        "success": False,
        "status": -1,
        "message": text,
        "merit_valid": False,
        "Xp": None,
        "Vp": None,
    }


def _parse_line(line: str, number: int, defaults: dict[str, Any]) -> dict[str, Any]:
    if not line.strip():
        raise ValueError("blank line, expected a JSON object")
    try:
        item = json.loads(line)
    except json.JSONDecodeError as error:
        raise ValueError(f"not valid JSON ({error.msg} at column {error.colno})") from None
    if not isinstance(item, dict):
        raise ValueError(f"expected a JSON object, got {type(item).__name__}")
    unknown = sorted(set(item) - set(BATCH_KEYS))
    if unknown:
        raise ValueError(f"unknown key(s) {', '.join(unknown)}; allowed: {', '.join(BATCH_KEYS)}")
    from capsule.cli import check_number

    for key, value in item.items():
        if isinstance(value, float):
            check_number(key, value)  # as the flags: no subnormal, nothing that overflows
    values = dict(defaults)
    if "friction" in item:  # the parameters not given take the law's own defaults
        values.update({name: None for name in all_law_parameters() if name not in item})
    values.update(item)
    return values
