"""Small helpers that write Typst markup: escaped text, numbers, tables, notes.

Everything here returns ``str`` (Typst markup) and is deterministic: numbers are
formatted with explicit digits, never with ``repr``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence

_SPECIAL = set("\\#$*_`<>@[]~/=+-\"'")


def text(value: object) -> str:
    """Escape plain text for Typst markup mode (no formatting survives)."""
    out = []
    for char in str(value):
        out.append("\\" + char if char in _SPECIAL else char)
    return "".join(out)


def raw(value: object) -> str:
    """Inline raw (monospace) text, for code names such as solver options."""
    return "`" + str(value).replace("`", "'") + "`"


def string(value: object) -> str:
    """A Typst string literal (for code mode, e.g. ``image("...")``)."""
    escaped = str(value).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


def number(value: float | None, digits: int = 3, *, signed: bool = False) -> str:
    """A fixed-point number, or an en dash for a missing value (None or NaN)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if round(value, digits) == 0:
        value = 0.0  # no "-0.000"
    formatted = f"{value:+.{digits}f}" if signed else f"{value:.{digits}f}"
    if formatted.startswith("-"):
        formatted = "−" + formatted[1:]  # a true minus sign
    return formatted


def scientific(value: float | None, digits: int = 1) -> str:
    """``1.2 × 10^-3`` as Typst markup (``digits`` after the point), or an en dash."""
    if value is None or not math.isfinite(value):
        return "–"
    if value == 0:
        return "0"
    exponent = math.floor(math.log10(abs(value)))
    mantissa = value / 10**exponent
    if round(abs(mantissa), digits) >= 10:
        exponent, mantissa = exponent + 1, mantissa / 10
    if exponent == 0:
        return number(value, digits)
    sign = "-" if mantissa < 0 else ""
    return f"${sign}{abs(mantissa):.{digits}f} times 10^({exponent})$"


def table(
    header: Sequence[str],
    rows: Iterable[Sequence[str]],
    *,
    align: str | None = None,
    caption: str | None = None,
    label: str | None = None,
    groups: Sequence[tuple[str, int]] | None = None,
) -> str:
    """A Typst table (cells are markup already), in a ``figure`` when captioned.

    ``groups``: an optional first header row of ``(title, columns spanned)`` cells.
    """
    columns = len(header)
    align = align or "(" + ", ".join(["left"] + ["right"] * (columns - 1)) + ")"
    head = [f"[{_bold(h)}]" for h in header]
    if groups:
        if sum(span for _, span in groups) != columns:
            raise ValueError("header groups must span all columns")
        group_cells = [
            f"table.cell(colspan: {span}, align: center)[{_bold(title)}]"
            if span > 1
            else f"[{_bold(title)}]"
            for title, span in groups
        ]
        head = [*group_cells, *head]
    cells = [f"table.header({', '.join(head)})"]
    for row in rows:
        if len(row) != columns:
            raise ValueError(f"row has {len(row)} cells, header has {columns}: {row}")
        cells.append(", ".join(f"[{cell}]" for cell in row))
    body = (
        f"table(columns: {columns}, align: {align}, stroke: none,"
        f" table.hline(), {', '.join(cells[:1])}, table.hline(stroke: 0.5pt),"
        f" {', '.join(cells[1:])}, table.hline())"
    )
    if caption is None:
        return f"#{body}\n"
    tag = f" <{label}>" if label else ""
    return f"#figure({body}, caption: [{caption}], kind: table){tag}\n"


def _bold(cell: str) -> str:
    return f"*{cell}*" if cell.strip() else ""


def note(body: str) -> str:
    """A boxed remark (markup)."""
    return f"#remark[{body}]\n"


def xref(label: str, fallback: str = "elsewhere in the report") -> str:
    """A reference to ``<label>`` that degrades to ``fallback`` text if it is absent."""
    return f"#xref(<{label}>, fallback: [{text(fallback)}])"


def paragraph(*parts: str) -> str:
    return " ".join(parts) + "\n\n"


# Plain-text names of the model's symbols (as the simulator's notes and the command line
# spell them) and their typeset form; longest names first so that "Omega2" is not read
# as "Omega" followed by "2".
_SYMBOLS = {
    "Omegamax": '$Omega_"max"$',
    "betamax": '$beta_"max"$',
    "Omega1": "$Omega_1$",
    "Omega2": "$Omega_2$",
    "beta1": "$beta_1$",
    "beta2": "$beta_2$",
    "Omega": "$Omega$",
    "omega": "$Omega$",
    "alpha0": "$alpha_0$",
    "alpha": "$alpha$",
    "beta": "$beta$",
    "delta": "$delta$",
    "eta": "$eta$",
    "tau": "$tau$",
    "mu": "$mu$",
    "Xp": "$X_p$",
    "Vp": "$V_p$",
}
_SYMBOL_PATTERN = re.compile(r"\b(" + "|".join(sorted(_SYMBOLS, key=len, reverse=True)) + r")\b")


def symbols(value: object) -> str:
    """Plain text with the model's symbol names (``beta = 0.47``) typeset as math."""
    parts = _SYMBOL_PATTERN.split(str(value))
    # re.split with one group alternates: text, symbol, text, symbol, ...
    return "".join(_SYMBOLS[part] if i % 2 else text(part) for i, part in enumerate(parts))


# The same symbols as the figure functions write them in their captions (Unicode, for a
# figure saved on its own), and their typeset form.
_UNICODE_SYMBOLS = {
    "Ωmax": '$Omega_"max"$',
    "Ω1": "$Omega_1$",
    "Ω2": "$Omega_2$",
    "βmax": '$beta_"max"$',
    "β1": "$beta_1$",
    "β2": "$beta_2$",
    "F̂X": "$hat(F)_X$",
    "T̂max": '$hat(T)_"max"$',
    "N̂": "$hat(N)$",
    "Ĝ": "$hat(G)$",
    "α0": "$alpha_0$",
    "μs": "$mu_s$",
    "τp": "$tau_p$",
    "Xp": "$X_p$",
    "Vp": "$V_p$",
    "Xₚ": "$X_p$",
    "Vₚ": "$V_p$",
    "≈": "$approx$",
    # Single letters last (the pattern tries longer names first).
    "α": "$alpha$",
    "β": "$beta$",
    "δ": "$delta$",
    "η": "$eta$",
    "μ": "$mu$",
    "τ": "$tau$",
    "ω": "$omega$",
    "Ω": "$Omega$",
}
_UNICODE_PATTERN = re.compile(
    "("
    + "|".join(
        (r"\b" + re.escape(k) + r"\b" if k.isascii() else re.escape(k))
        for k in sorted(_UNICODE_SYMBOLS, key=len, reverse=True)
    )
    + ")"
)


def caption_symbols(value: object) -> str:
    """A figure function's plain caption (or any label in Unicode) as markup: its Greek
    letters, subscripted and hatted symbols (``μ``, ``Ω1``, ``Ωmax``, ``F̂X``, ``Xp``, ...)
    typeset as math, the rest escaped text."""
    parts = _UNICODE_PATTERN.split(str(value))
    return "".join(_UNICODE_SYMBOLS[part] if i % 2 else text(part) for i, part in enumerate(parts))
