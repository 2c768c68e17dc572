"""``capsule design``: SI design mode, a robot and its DC motor in SI units.

Examples::

    capsule design --rpm 114 --json
    capsule design --box-mass 0.5 --particle-mass 0.1 --radius 0.05 --rpm 600 --voltage 12 --json

Inputs in SI (masses in kg, radius in m, rotor speed in rpm, motor data as in
``capsule.motor.DCMotor``); prints the steady-state motion at constant speed (exact
stick-slip, ``--k`` periods from rest) in m/s, W, J and J/m, the motor's peak current and
voltage against its limits, the energy balance, and the dimensionless groups the run
used (``mu``, ``beta``, ``Omega``, ``c``, ``iota``, ``rho``, ...). A gait whose peak
voltage or current exceeds ``--voltage`` or ``--current`` is infeasible: ``success``
false, ``status`` -2 (``infeasible``), the message says which limit; exit status 1.
"""

from __future__ import annotations

import argparse
import re

from capsule.parameters import ParameterError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "design",
        help="SI design mode: robot and DC motor in SI units; speed [m/s], power [W], J/m",
        description=__doc__.split("\n\n")[0],
    )
    add_robot_arguments(p)
    p.add_argument("--rpm", type=float, default=114.0, help="rotor speed [rev/min]")
    p.add_argument("--k", type=int, default=20, help="measured period (default 20)")
    add_motor_arguments(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=_design)


def add_robot_arguments(p: argparse.ArgumentParser) -> None:
    """The robot in SI units: ``--box-mass``, ``--particle-mass``, ``--radius``, ``--mu``."""
    p.add_argument("--box-mass", type=float, default=1.0, help="box mass M [kg] (default 1)")
    p.add_argument(
        "--particle-mass", type=float, default=0.3, help="particle mass m [kg] (default 0.3)"
    )
    p.add_argument("--radius", type=float, default=0.2, help="arm radius r [m] (default 0.2)")
    p.add_argument("--mu", type=float, default=0.4, help="friction coefficient (default 0.4)")


def add_motor_arguments(p: argparse.ArgumentParser) -> None:
    """The DC gear motor's data (``capsule.motor.DCMotor``); read by :func:`motor_from_args`."""
    # Defaults None: capsule.motor.DCMotor's (not imported while the parser is built).
    p.add_argument("--torque-constant", type=float, help="k_t [N m/A] (default 0.03)")
    p.add_argument("--resistance", type=float, help="R [ohm] (default 3)")
    p.add_argument("--inductance", type=float, help="L [H] (default 3e-4)")
    p.add_argument("--gear-ratio", type=float, help="n (default 30)")
    p.add_argument("--gear-efficiency", type=float, help="(default 0.8)")
    p.add_argument("--voltage", type=float, help="supply voltage [V] (default 24)")
    p.add_argument("--current", type=float, help="current limit [A] (default 3)")
    p.add_argument("--regeneration", action="store_true", help="braking power is recovered")


def motor_from_args(args: argparse.Namespace):
    """The ``capsule.motor.DCMotor`` of :func:`add_motor_arguments`' options."""
    from capsule.motor import DCMotor

    given = {
        "torque_constant": args.torque_constant,
        "resistance": args.resistance,
        "inductance": args.inductance,
        "gear_ratio": args.gear_ratio,
        "gear_efficiency": args.gear_efficiency,
        "voltage_limit": args.voltage,
        "current_limit": args.current,
    }
    return DCMotor(
        **{k: v for k, v in given.items() if v is not None}, regeneration=args.regeneration
    )


DESIGN_FLAGS = {
    "box_mass_kg": "--box-mass",
    "particle_mass_kg": "--particle-mass",
    "radius_m": "--radius",
    "mu": "--mu",
}
"""The command-line flag of each :class:`capsule.design.RobotDesign` field it sets."""


def _design(args: argparse.Namespace) -> int:
    from capsule.cli import to_json
    from capsule.design import DesignStatus, RobotDesign, drive_limits_exceeded
    from capsule.progress import running
    from capsule.provenance import provenance
    from capsule.simulation import simulate

    motor = motor_from_args(args)
    try:
        design = RobotDesign(
            box_mass_kg=args.box_mass,
            particle_mass_kg=args.particle_mass,
            radius_m=args.radius,
            mu=args.mu,
            motor=motor,
        )
    except ParameterError as error:
        # The design's fields carry their units in their names; the user typed the flags.
        message = str(error)
        for field, flag in DESIGN_FLAGS.items():
            message = re.sub(rf"\b{field}\b", flag, message)
        raise ParameterError(message) from None
    params = design.parameters(args.rpm)
    groups = design.motor_groups()
    with running("design"):
        result = simulate(params, k=args.k, record=False, motor=groups)
    data = result.as_dict()
    data["si"] = design.si_figures(result.energy, result.Vp, result.tau_p)
    data["si"]["rotor_rpm"] = args.rpm
    data["si"]["voltage_limit_v"] = motor.voltage_limit
    data["si"]["current_limit_a"] = motor.current_limit
    data["groups"] = design.groups(params.omega)
    data["motor"] = motor.as_dict()
    data["provenance"] = provenance()
    status = DesignStatus(int(result.status))
    exceeded = drive_limits_exceeded(data["si"], motor) if result.success else []
    if exceeded:
        # The motion is computed at a prescribed speed the motor cannot hold: not a design.
        status = DesignStatus.INFEASIBLE
        data["message"] = "infeasible: " + "; ".join(exceeded)
    data["success"] = status >= 0
    data["status"] = int(status)
    data["status_name"] = str(status)
    data["drive_feasible"] = not exceeded
    if args.json:
        print(to_json(data))
    else:
        from capsule.results import text_lines

        shown = {"status": data["message"]} if exceeded else {}
        print("\n".join(text_lines({**shown, **data["si"], **data["groups"]})))
    return 0 if data["success"] else 1
