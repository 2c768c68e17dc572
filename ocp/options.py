"""How to solve the rotor OCP (not what): ``SolverOptions``, the first-look ``QUICK``.

Below the solver modules of ``ocp`` (``ocp.sequence``, ``ocp.search``, ``ocp.pipeline``
and ``ocp.solver`` read it; ``ocp.solver`` re-exports its names): it imports the
settings, the problem and the sequence codes only.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

from capsule.modes import canonical
from capsule.parameters import ParameterError
from ocp.codes import code_of, cyclic_sequences
from ocp.problem import Formulation
from ocp.settings import IPOPT_DEFAULTS, SETTINGS, StageSettings

MAX_INTERVALS = 1000  # above: allow_large_mesh (memory and time grow fast with the mesh)
WALL_CLOCK_IPOPT_OPTIONS = ("max_wall_time", "max_cpu_time")
_IPOPT = dict(IPOPT_DEFAULTS)


def _integer(name: str, value, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if not (isinstance(value, float) and value.is_integer()):
            allowed = f"[{low}, {high}]" if high is not None else f">= {low}"
            raise ParameterError(f"{name} must be an integer {allowed}, got {value!r}")
    value = int(value)
    if value < low or (high is not None and value > high):
        allowed = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ParameterError(f"{name} must be an integer {allowed}, got {value}")
    return value


def _positive(name: str, value, high: float | None = None) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not (math.isfinite(number) and number > 0.0 and (high is None or number < high)):
        allowed = f"0 < {name} < {high:g}" if high is not None else f"{name} > 0 (finite)"
        raise ParameterError(f"{name} must satisfy {allowed}, got {value!r}")
    return number


@dataclass(frozen=True)
class SolverOptions:
    """How to solve (not what): transcription, search and verification settings.

    Attributes:
        formulation: ``exact`` (multi-phase stick/slip) or ``smoothed`` (arctan, eta).
        degree: Radau collocation degree (2..9).
        intervals: collocation intervals of the full mesh, 8..``MAX_INTERVALS``
            (more with ``allow_large_mesh``), split over the phases in proportion to
            their durations (at least 4 per phase).
        mode_sequences: sequences searched (codes such as ``"+0-0"`` or tuples of
            modes); ``None``: every cyclic sequence of up to ``max_phases`` phases.
        max_phases: longest sequence of the default search (2..6).
        screen_intervals: intervals of the coarse screening mesh (capped at ``intervals``).
        screen_max_iter: IPOPT iteration limit of a screening or grow solve (one
            stopped there at a feasible point still ranks its sequence).
        pumped_start: screen the sequences of four or more phases from the pumped
            rotor program with as many oscillations as forward phases too (every
            sequence when the box rests at constant speed; ``ocp.search.start_fits``).
        grow: best screened sequences a phase is inserted into, between two phases
            or inside one (``ocp.search.grown_tasks``; 0: no grow step).
        refine: best distinct sequences re-solved on the full mesh (at least 1), the
            first one stopped at ``screen_max_iter`` on the coarse mesh from its next
            start too (``ocp.search.second_start``); when none of them passes
            verification, the next ones are tried (``ocp.policy.EXTRA_FINALISTS`` more
            at most).
        workers: processes for the candidates (1: in this process).
        align_switches: re-solve the best verified candidates (``ALIGNED_CANDIDATES``,
            side by side) with their largest control jumps on free phase boundaries
            (``ocp.search.align_task``); an aligned optimum is reported when it
            verifies and reaches more from rest.
        warm_first: with a ``warm_start`` (``solve(..., warm_start=previous)``, e.g. the
            optimum at a neighbouring ``mu``), re-solve its own NLP first (its phases and
            intervals, from its primal and dual solution) and certify that no other mode
            sequence can overtake it (``ocp.pipeline.warm_certificate``: the sequences
            whose coarse value could come within ``warm_margin`` are screened again);
            when the re-solve verifies and the certificate passes it is the answer and
            nothing is searched, otherwise the full search runs (the warm start one of
            its refined candidates). On by default; off: always the full search.
        warm_margin: the certificate's margin, a share of the warm sequence's coarse
            value (0 < warm_margin < 1): another sequence this close to it on the coarse
            mesh, at the new parameters, sends the solve to the full search (the
            refinement of a close sequence can gain more than the warm one's; up to
            1.5 % on the basic problem).
        max_iter, tol: IPOPT iteration limit and tolerance of the full-mesh solves (the
            refine and align solves stop at ``settings.candidate.tol`` if ``tol`` is smaller;
            the polish of the answer and the fixed-rotor solves use ``tol``).
        time_limit_s: optional wall-clock limit of the whole solve; when it runs out
            the solve stops with status ``time_limit`` and no result (it never picks
            which iterate is reported). ``None``: no limit.
        verify: re-simulate the refined candidates exactly (without it no candidate
            is confirmed, so the figures of merit stay null).
        verify_periods: periods simulated from rest at most, to reach the orbit.
        keep_best_of_warm_start: never report worse than a warm start this problem relaxes.
        allow_large_mesh: accept ``intervals`` above ``MAX_INTERVALS``.
        ipopt_options: extra IPOPT options (no wall-clock limits: those would make the
            result depend on the machine's load).
        settings: the engine's constants, per stage of the search, each with its reason
            (``ocp.settings.StageSettings``; default ``ocp.settings.SETTINGS``).
    """

    formulation: Formulation = Formulation.EXACT
    degree: int = 3
    intervals: int = 200
    mode_sequences: tuple | None = None
    max_phases: int = 5
    screen_intervals: int = 24
    screen_max_iter: int = 60
    pumped_start: bool = True
    grow: int = 2
    refine: int = 3
    workers: int = 2
    align_switches: bool = True
    warm_first: bool = True
    warm_margin: float = 0.01
    max_iter: int = _IPOPT["ipopt.max_iter"]
    tol: float = _IPOPT["ipopt.tol"]
    time_limit_s: float | None = None
    verify: bool = True
    verify_periods: int = 400
    keep_best_of_warm_start: bool = True
    allow_large_mesh: bool = False
    ipopt_options: dict = field(default_factory=dict)
    settings: StageSettings = SETTINGS

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        try:
            set_("formulation", Formulation(self.formulation))
        except ValueError:
            raise ParameterError(
                f"formulation must be 'exact' or 'smoothed', got {self.formulation!r}"
            ) from None
        set_("degree", _integer("degree", self.degree, 2, 9))
        high = None if self.allow_large_mesh else MAX_INTERVALS
        set_("intervals", _integer("intervals", self.intervals, 8, high))
        set_("max_phases", _integer("max_phases", self.max_phases, 2, 6))
        set_("screen_intervals", _integer("screen_intervals", self.screen_intervals, 8, high))
        set_("screen_max_iter", _integer("screen_max_iter", self.screen_max_iter, 1))
        set_("grow", _integer("grow", self.grow, 0))
        set_("refine", _integer("refine", self.refine, 1))
        set_("workers", _integer("workers", self.workers, 1, 64))
        set_("max_iter", _integer("max_iter", self.max_iter, 1))
        set_("tol", _positive("tol", self.tol, high=1.0))
        if self.time_limit_s is not None:
            set_("time_limit_s", _positive("time_limit_s", self.time_limit_s))
        set_("verify_periods", _integer("verify_periods", self.verify_periods, 2))
        set_("warm_margin", _positive("warm_margin", self.warm_margin, high=1.0))
        for key in self.ipopt_options:
            if str(key).removeprefix("ipopt.") in WALL_CLOCK_IPOPT_OPTIONS:
                raise ParameterError(
                    f"ipopt_options may not set {key!r}: a wall-clock stopping rule makes "
                    "the result depend on the machine's load (use time_limit_s)"
                )
        if not isinstance(self.settings, StageSettings):
            raise ParameterError("settings must be an ocp.settings.StageSettings")
        if self.mode_sequences is not None:
            set_("mode_sequences", tuple(_sequence_code(s) for s in self.mode_sequences))
            if not self.mode_sequences:
                raise ParameterError("mode_sequences must list at least one sequence")

    @property
    def sequences(self) -> tuple[str, ...]:
        """Canonical codes searched (``+`` forward, ``0`` stick, ``-`` backward)."""
        if self.mode_sequences is None:
            return cyclic_sequences(self.max_phases)
        return tuple(dict.fromkeys(canonical(s) for s in self.mode_sequences))

    def ipopt(self, max_iter: int | None = None) -> dict:
        """CasADi's IPOPT options: ``max_iter`` (default ``self.max_iter``), ``tol``, and
        ``ipopt_options`` on top."""
        opts = {
            "ipopt.max_iter": int(self.max_iter if max_iter is None else max_iter),
            "ipopt.tol": float(self.tol),
        }
        opts.update(self.ipopt_options)
        return opts


def _sequence_code(sequence) -> str:
    from ocp.problem import parse_mode_sequence

    modes = parse_mode_sequence(sequence)
    return code_of(modes)


# A first look: a coarse full mesh, the whole search (all sequences) on fewer starts, and
# no align stage (it triples the time of a first look; on the basic problem the answer is
# then about 1% below the aligned one).
QUICK = SolverOptions(intervals=60, screen_intervals=20, grow=1, refine=1, align_switches=False)
