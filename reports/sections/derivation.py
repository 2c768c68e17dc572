"""Section: the model, typeset from the SymPy derivation (paper, Eqs. 1-15).

Every displayed equation is printed by ``derivation.typst`` from the derived expressions
(``derivation.artifacts.equations()``, ``derivation.limits.characteristic_limits()``), as
stored by ``python -m derivation.generate`` (``derivation.artifacts.stored_derivation``:
read many times faster than derived, as ``benchmarks/bench_startup.py`` measures; a test
keeps the stored record equal to a fresh derivation). Compact forms (``N = 1 + 2 beta - F_X``) are shown
only after SymPy has verified that they equal the derived expression.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import sympy as sp

from derivation import paper
from derivation.artifacts import stored_derivation
from derivation.mechanics import (
    Omega,
    alpha_d,
    alpha_dd,
    beta,
    friction_force,
    mu,
)
from derivation.typst import typst_math
from reports import markup
from reports.sections import BuildContext, Section

KEY = "derivation"
TITLE = "Model and derivation"

FX = sp.Symbol("F_X")


def _math(expr: sp.Expr) -> str:
    return typst_math(expr, function_arguments=False)


def _display(lhs: str, expr: sp.Expr, tag: str | None = None) -> str:
    """A displayed equation, numbered by the report; ``tag`` is the paper's number it generalises."""
    equation = f"$ {lhs} = {_math(expr)} $"
    if tag is None:
        return equation + "\n"
    return (
        f"#grid(columns: (1fr, auto), align: horizon, column-gutter: 1em, [{equation}],"
        f" [#text(size: 0.85em)[paper: ({tag})]])\n"
    )


def _verified(compact: sp.Expr, derived: sp.Expr) -> sp.Expr:
    """Return ``compact`` after SymPy confirms it equals ``derived``; raise otherwise."""
    difference = sp.expand_trig(compact - derived)
    # Expanding proves most of these identities at once; simplify decides the rest.
    if sp.expand(difference) != 0 and sp.simplify(difference) != 0:
        raise AssertionError(f"compact form {compact} differs from the derivation {derived}")
    return compact


def _collected(expr: sp.Expr) -> sp.Expr:
    return sp.collect(sp.factor_terms(expr), [alpha_d**2, alpha_dd])


def _limit_form(expr: sp.Expr) -> sp.Expr:
    """``sqrt(factored square)``: the derived limit in the paper's shape, a factor
    ``mu - 1`` of the denominator written ``1 - mu`` with the sign taken into the
    numerator (for ``mu < 1`` nothing under the root is then negative)."""
    numerator, denominator = sp.fraction(sp.factor(expr**2))
    factors = sp.Mul.make_args(denominator)
    if mu - 1 in factors:
        numerator = -numerator
        factors = tuple(sp.Add(1, -mu, evaluate=False) if f == mu - 1 else f for f in factors)
    quotient = sp.Mul(
        numerator, sp.Pow(sp.Mul(*factors, evaluate=False), -1, evaluate=False), evaluate=False
    )
    return sp.Pow(quotient, sp.Rational(1, 2), evaluate=False)


def _ratio_form(expr: sp.Expr) -> sp.Expr:
    """``mu / (sqrt(2) Omega^2 (1 -+ mu) -+ 2 mu)``: a mass-ratio limit with its
    denominator grouped in ``Omega^2`` and a leading minus sign taken into it."""
    numerator, denominator = sp.fraction(sp.together(expr))
    denominator = sp.expand(denominator)
    if numerator.could_extract_minus_sign():
        numerator, denominator = -numerator, -denominator
    grouped = sp.collect(denominator, Omega**2, evaluate=False)
    if set(grouped) - {Omega**2, sp.S.One}:
        return expr
    coefficient = sp.expand(grouped.get(Omega**2, sp.S.Zero) / sp.sqrt(2))
    if coefficient.has(mu):  # 1 + mu or 1 - mu, in that order
        sign = 1 if coefficient.coeff(mu) > 0 else -1
        coefficient = sp.Add(coefficient - sign * mu, sign * mu, evaluate=False)
    factors = (sp.sqrt(2), Omega**2) + (() if coefficient == 1 else (coefficient,))
    term = sp.Mul(*factors, evaluate=False)
    denominator = sp.Add(term, grouped.get(sp.S.One, sp.S.Zero), evaluate=False)
    return sp.Mul(numerator, sp.Pow(denominator, -1, evaluate=False), evaluate=False)


def build(ctx: BuildContext) -> Section:
    derived = stored_derivation()
    eqs = derived.equations
    lim = derived.limits
    fx_general = eqs["propelling_force"]
    normal_general = eqs["normal_reaction"]
    fx_compact = _verified(_collected(fx_general), fx_general)
    normal_compact = _verified(
        sp.Add(1 + 2 * beta, -_collected(fx_general), evaluate=False), normal_general
    )
    # The equation of motion in terms of F_X, checked by substituting F_X back.
    acceleration_in_fx = (FX - friction_force) / (1 + 2 * beta)
    _verified(acceleration_in_fx.subs(FX, fx_general), eqs["acceleration"])
    fx_constant, normal_constant = derived.constant_speed_forces
    fx_constant = _verified(sp.factor_terms(fx_constant), fx_constant)
    normal_constant = _verified(
        sp.Add(1 + 2 * beta, sp.factor_terms(normal_constant - 1 - 2 * beta), evaluate=False),
        normal_constant,
    )

    out = [
        markup.paragraph(
            "A box of mass $M$ slides along $x$ on a rough floor (friction coefficient $mu$);",
            "two particles of mass $m$ revolve on circles of radius $r$ about axes fixed to",
            "the box, in opposite directions, with a common angle $alpha(t)$. The rotor angle is",
            "a prescribed function of time, not necessarily $omega t$. Lagrange's equations, with",
            "the floor's reaction $N$ as the multiplier of $y = 0$ and friction $T$ as the",
            "generalised force on $x$, are derived by SymPy (`derivation.mechanics`);",
            "every equation below is printed from the derived expressions by",
            "`derivation.typst`, not retyped.",
        ),
        ctx.figure(
            schematic_figure(),
            "schematic",
            "*Paper Figs. 1 and 2* redrawn from the model: the box on the rough floor with the "
            "two particles (blue) on their circles of radius $r$ about axes fixed to the box, "
            "at $alpha = pi\\/4, 3pi\\/4, 5pi\\/4, 7pi\\/4$ (the paper's Fig. 2a-d); red: the inertial "
            "forces $F_1, F_2$ on the axes; black: their horizontal resultant, the "
            "propelling force (zero in (b) and (d), where the two forces cancel along $x$) "
            f"at constant speed $F_X = {_math(fx_constant)}$ (the paper's Eq. 9a).",
            paper_item="Fig. 1",
            width="95%",
        ),
        "== Equations of motion for a time-varying rotor angle\n",
        markup.paragraph("In SI units, with dots for $d/(d t)$:"),
        _display("dot.double(x)", eqs["dimensional_acceleration"]),
        _display("N", eqs["dimensional_normal_reaction"]),
        markup.paragraph(
            "Dimensionless form (the paper's Eq. 6): $tau = omega_0 t$, $omega_0 = sqrt(g/r)$,",
            "$X = x/r$, $beta = m/M$; primes are $d/(d tau)$, forces are divided by $M g$.",
            "The $alpha''$ terms are what a time-varying rotor speed adds to the paper's",
            "Eqs. (9a, 9b):",
        ),
        _display("F_X", fx_compact, "9a"),
        _display("N", normal_compact, "9b"),
        _display("X''", acceleration_in_fx, "7"),
        markup.paragraph(
            "At constant speed ($alpha' = Omega$, $alpha'' = 0$) the propelling force is",
            f"$F_X = {_math(fx_constant)}$ and $N = {_math(normal_constant)}$, the paper's",
            "Eq. (9). Lift-off is $N < 0$; the planar model then no longer holds.",
        ),
        "== Friction laws\n",
        markup.paragraph(
            "Friction over $M g$, for sliding velocity $V = X'$ (the paper's Eqs. 13-15):"
        ),
        _display("T", eqs["friction_coulomb"], "13"),
        _display("T_1", eqs["friction_smoothed_coulomb"], "14"),
        _display("T_2", eqs["friction_smoothed_stribeck"], "15"),
        markup.paragraph(
            "Both smoothed laws vanish at $V = 0$, so a smoothed box never truly sticks; the",
            "exact (Filippov) model instead holds the box at rest while",
            "$abs(F_X) <= mu N$, and slips with the kinetic law",
            '$T = mu N op("sgn")(V) \\/ (1 + delta abs(V))$, the limit $eta -> infinity$ of',
            "the paper's Eq. (15) ($delta = 0$: Coulomb).",
        ),
        "== Characteristic speeds and mass ratios\n",
        markup.paragraph(
            f"$F_X$ peaks at $alpha_1 = {_math(lim.alpha_max)}$ and is least at",
            f"$alpha_2 = {_math(lim.alpha_min)}$. Motion starts when",
            # A space before the argument: Typst reads ``F_X(a)`` as the subscript ``X(a)``.
            "$F_X (alpha_1) > mu N(alpha_1)$, backward slip when",
            "$-F_X (alpha_2) > mu N(alpha_2)$,",
            "lift-off when $N(alpha_1) < 0$. SymPy solves each for $Omega$ and for $beta$",
            "(the paper's Eqs. 11, 12):",
        ),
    ]
    limit_rows = [
        ("Omega_1", lim.omega1, "omega1"),
        ("Omega_2", lim.omega2, "omega2"),
        ('Omega_"max"', lim.omega_max, "omega_max"),
    ]
    for lhs, expr, _ in limit_rows:
        out.append(_display(lhs, _verified(_limit_form(expr), expr)))
    for lhs, expr in (("beta_1", lim.beta1), ("beta_2", lim.beta2), ('beta_"max"', lim.beta_max)):
        out.append(_display(lhs, _verified(_ratio_form(expr), expr)))

    basic = {mu: sp.Rational(2, 5), beta: sp.Rational(3, 10), Omega: sp.Rational(17, 10)}
    values = {name: float(expr.subs(basic)) for name, expr in lim.as_dict().items()}
    labels = {
        "omega1": "$Omega_1$",
        "omega2": "$Omega_2$",
        "omega_max": '$Omega_"max"$',
        "beta1": "$beta_1$ at $Omega = 1.7$",
        "beta2": "$beta_2$ at $Omega = 1.7$",
        "beta_max": '$beta_"max"$ at $Omega = 1.7$',
    }
    rows = []
    for name in ("omega1", "omega2", "omega_max", "beta1", "beta2", "beta_max"):
        printed = paper.PRINTED_LIMITS.get(name)
        rows.append(
            [
                labels[name],
                markup.number(values[name], 6),
                markup.number(printed, 2) if printed is not None else "not printed",
            ]
        )
    out.append(
        markup.table(
            ["limit", "derived (6 digits)", "paper"],
            rows,
            caption="Characteristic limits for the basic dataset (the paper's Eq. 8: $mu = 0.4$, "
            "$beta = 0.3$), evaluated from the derived expressions.",
            label="tab-limits",
        )
    )
    tau = {name: 2 * math.pi / values[name] for name in ("omega2", "omega_max")}
    tau_label = {1.59: 2 * math.pi / 1.59, 1.94: 2 * math.pi / 1.94}
    printed_tau = {1.59: paper.TABLE1[1.59][0], 1.94: paper.TABLE1[1.94][0]}
    discriminates = [
        label for label in (1.59, 1.94) if round(tau_label[label], 2) != printed_tau[label]
    ]
    out.append(
        markup.paragraph(
            'The rows of the paper\'s Table 1 labelled 1.59 and 1.94 sit at $Omega_2$ and $Omega_"max"$:',
            f"$2 pi \\/ Omega_2 = {markup.number(tau['omega2'], 4)}$ and",
            f'$2 pi \\/ Omega_"max" = {markup.number(tau["omega_max"], 4)}$ round to the',
            f"printed periods {printed_tau[1.59]:.2f} and {printed_tau[1.94]:.2f}, while",
            f"$2 pi \\/ 1.59 = {markup.number(tau_label[1.59], 4)}$ and",
            f"$2 pi \\/ 1.94 = {markup.number(tau_label[1.94], 4)}$.",
            "The period alone rules out the labelled speed for the row"
            + ("s " if len(discriminates) > 1 else " ")
            + (" and ".join(f"{d:.2f}" for d in discriminates) or "(none)")
            + f"; the displacements decide the rest ({markup.xref('sec-table1', 'the Table 1 section')}).",
        )
    )
    checks = derived.checks
    out.append(
        markup.table(
            ["check against the paper", "result"],
            [
                [c.statement or markup.text(c.name), "pass" if c.passed else "*FAIL*"]
                for c in checks
            ],
            caption="The derivation checked against the paper's printed equations "
            "(symbolic: SymPy simplifies the difference to zero) and printed values "
            "(rounded to the printed digits).",
            label="tab-checks",
        )
    )
    ctx.paper_item("Eqs. 1-16", "sec-derivation")
    ctx.paper_item("Fig. 2", "fig-schematic")
    numbers = {
        "limits_basic_dataset": values,
        "limits_paper": dict(sorted(paper.PRINTED_LIMITS.items())),
        "checks": {c.name: c.passed for c in checks},
        "expressions": {name: str(expr) for name, expr in sorted(eqs.items())},
    }
    return Section("derivation", TITLE, "".join(out), numbers=numbers)


def schematic_figure() -> Any:
    """Figs. 1-2: the box and the particles at four rotor angles, from the model's positions.

    Positions come from ``derivation.mechanics.particle_positions`` (relative to each
    axis: particle 1 at ``r (sin a, cos a)``, particle 2 at ``r (cos a, sin a)``); the red
    arrows are the inertial (centrifugal) forces on the axes, along axis -> particle; the
    black arrow is the propelling force ``F_X`` of the generated ``forces`` function
    (Eq. 9a) at unit speed and mass ratio.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    from derivation.mechanics import particle_positions, r
    from derivation.model import numpy_functions

    forces = numpy_functions()["forces"]

    angle = sp.Symbol("a", real=True)
    p1, p2 = particle_positions(sp.Integer(0), sp.Integer(0), angle)
    positions = sp.lambdify(angle, (p1.subs(r, 1), p2.subs(r, 1)), "numpy")
    fig, axes = plt.subplots(1, 4, figsize=(9.0, 2.6), layout="constrained")
    cases = (
        ("(a)", np.pi / 4),
        ("(b)", 3 * np.pi / 4),
        ("(c)", 5 * np.pi / 4),
        ("(d)", 7 * np.pi / 4),
    )
    for ax, (tag, a) in zip(axes, cases, strict=True):
        ax.add_patch(Rectangle((-2.2, -1.4), 4.4, 2.8, fill=False, linewidth=1.2))
        ax.plot([-3.0, 3.0], [-1.4, -1.4], color="0.3", linewidth=0.8)
        ax.fill_between([-3.0, 3.0], -1.7, -1.4, color="0.85", linewidth=0)
        first, second = positions(a)
        for centre, particle, name in (((-1.0, 0.0), first, "1"), ((1.0, 0.0), second, "2")):
            cx, cy = centre
            px, py = cx + float(np.ravel(particle)[0]), cy + float(np.ravel(particle)[1])
            ax.add_patch(Circle(centre, 1.0, fill=False, linestyle="--", linewidth=0.6))
            ax.plot([cx, px], [cy, py], color="0.4", linewidth=0.8)
            ax.plot(cx, cy, "k+", markersize=5)
            ax.plot(px, py, "o", color="tab:blue", markersize=6)
            ax.annotate(
                "",
                xy=(px + 0.8 * (px - cx), py + 0.8 * (py - cy)),
                xytext=(px, py),
                arrowprops={"arrowstyle": "->", "color": "tab:red", "linewidth": 1.0},
            )
            ax.text(px, py + 0.25, f"m{name}", fontsize=7, ha="center")
        # The horizontal resultant at unit speed and unit mass ratio, from the generated
        # model (Eq. 9a at alpha' = 1, alpha'' = 0, beta = 1): proportional to F_X.
        fx = float(forces(a, 1.0, 0.0, 1.0)[0])
        if abs(fx) > 1e-9:
            ax.annotate(
                "",
                xy=(0.9 * fx, 1.9),
                xytext=(0.0, 1.9),
                arrowprops={"arrowstyle": "->", "color": "k", "linewidth": 1.4},
            )
        else:  # the forces cancel horizontally: a zero-length arrow would draw a dot
            ax.text(0.0, 1.9, r"$F_X = 0$", fontsize=7, ha="center", va="center")
        ax.set_title(f"{tag} α = {a / np.pi:.2f}π", fontsize=8)
        ax.set_xlim(-3.0, 3.0)
        ax.set_ylim(-1.8, 2.3)
        ax.set_aspect("equal")
        ax.axis("off")
    return fig
