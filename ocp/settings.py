"""Every constant that shapes the OCP's search, grouped per stage, each with its reason.

``SETTINGS`` holds one frozen value per stage of ``ocp.pipeline.PIPELINE``; the modules
of the stages (``ocp.search``, ``ocp.align``, ``ocp.policy``, ``ocp.profiles``) read their
constants from it, so each is defined once, here. ``IPOPT_DEFAULTS`` are the IPOPT
options every NLP of ``ocp`` starts from (``ocp.transcription``); a stage changes only
what it lists. The user's knobs (mesh, counts of candidates, tolerances, workers) are
``ocp.SolverOptions``; these are the engine's, fixed by measurements on the sample
problems and the held-out set (``benchmarks/bench_ocp_heldout.py``).

Imports nothing of ``ocp``: the bottom of its import graph.
"""

from __future__ import annotations

from dataclasses import dataclass, field

Options = tuple[tuple[str, object], ...]  # IPOPT options as sorted (name, value) pairs

IPOPT_DEFAULTS: Options = (
    # Quiet: the progress lines of capsule.progress say what runs.
    ("ipopt.print_level", 0),
    ("print_time", False),
    ("ipopt.sb", "yes"),
    # An NLP that needs more is wandering (a structure change); SolverOptions.max_iter.
    ("ipopt.max_iter", 1000),
    # The optimality tolerance of the answer's last solve (SolverOptions.tol).
    ("ipopt.tol", 1e-9),
    ("ipopt.acceptable_tol", 1e-6),
    # Adaptive barrier: the starts are far from the optimum (constant speed, a coarse
    # optimum on another mesh); the monotone rule spends many more iterations there.
    ("ipopt.mu_strategy", "adaptive"),
    ("ipopt.linear_solver", "mumps"),
)
"""The IPOPT options of every NLP of ``ocp`` unless a stage says otherwise."""


def ipopt_options(*changes: dict | Options) -> dict:
    """``IPOPT_DEFAULTS`` as a dict, with ``changes`` applied in order."""
    options = dict(IPOPT_DEFAULTS)
    for change in changes:
        options.update(dict(change))
    return options


@dataclass(frozen=True)
class ScreenSettings:
    """The coarse stages, screen and grow (``ocp.search``)."""

    checks_per_interval: int = 3
    """N checks per interval on the coarse mesh (the full mesh has more, about T / 1000
    apart): the coarse optimum only ranks its sequence and seeds the refinement."""
    tol: float = 1e-6
    """The coarse stages only rank sequences and seed the refinement, which converges
    to ``CandidateSettings.tol``: a looser tolerance saves the endgame iterations."""
    acceptable_tol: float = 1e-4
    expand: bool = True
    """Small NLPs: CasADi's SX expansion doubles the build and makes each IPOPT
    iteration cheaper; over the basic search's coarse NLPs the two about cancel
    (``benchmarks/bench_ocp.py`` prints the time per iteration, build included)."""
    seed_feasibility_tol: float = 1e-4
    """A coarse solve stopped by its iteration limit at a point this close to feasible
    still ranks its sequence and seeds the refinement, which converges on its own: the
    limit can then be low without losing the sequences that converge slowly there."""
    new_phase_fraction: float = 0.02
    """Duration of a phase inserted by the grow step, as a share of T (a phase that can
    appear only by continuation from a neighbouring optimum starts short)."""


@dataclass(frozen=True)
class CandidateSettings:
    """The full-mesh candidates, refine and align (``ocp.pipeline``)."""

    tol: float = 1e-6
    """The refined and aligned candidates are ranked against each other and
    re-simulated (verification to 0.5 %); a warm start's re-solve converges to
    ``SolverOptions.tol``. At this tolerance their Xp moves by a few 1e-6 of itself
    and the endgame iterations (a quarter of those solves' on the basic problem) are
    saved."""
    constraint_tol: float = 1e-7
    """The constraints are still met 10 times inside the certificate's periodicity
    bound (a tighter one changes IPOPT's path, not only its end)."""
    second_start_feasibility_tol: float = 1e-3
    """The second start of a finalist stopped at the iteration limit may be further from
    feasible than a seed: it is only refined, so its value never ranks its sequence."""


@dataclass(frozen=True)
class PolicySettings:
    """Which candidate is the answer (``ocp.policy``)."""

    extra_finalists: int = 8
    """When no refined candidate passes verification, the next screened sequences are
    refined and checked, ``workers`` at a time, this many at most."""


@dataclass(frozen=True)
class AlignSettings:
    """The align stage: switch times on free phase boundaries (``ocp.align``)."""

    candidates: int = 1
    """Verified candidates aligned (side by side, one per worker)."""
    max_iter: int = 300
    """The align stage moves the switch times from a converged optimum: when it needs
    more iterations than this, it is wandering (a structure change), and its answer is
    not used."""
    warm_start_ipopt: Options = (
        ("ipopt.mu_strategy", "monotone"),
        ("ipopt.mu_init", 1e-6),
        ("ipopt.bound_push", 1e-8),
        ("ipopt.bound_frac", 1e-8),
    )
    """It starts at a converged optimum (same mesh and control, phases split): a small,
    monotone barrier parameter keeps IPOPT there instead of re-centring the iterate (the
    adaptive rule raised it to ~1 and spent hundreds of iterations)."""
    retries: tuple[Options, ...] = (
        (("ipopt.bound_push", 1e-6), ("ipopt.bound_frac", 1e-6)),
        (("ipopt.bound_push", 1e-6), ("ipopt.bound_frac", 1e-6), ("ipopt.mu_strategy", "adaptive")),
    )  # fmt: skip
    """A failed align solve is retried further inside the bounds, with N checked at more
    points per interval (its intervals may be up to 1.5x longer than refined ones): with
    the monotone barrier, then (if it fails again) with IPOPT's adaptive one. Each
    rescues cases the other does not."""
    retry_extra_checks: int = 2
    switch_jump: float = 0.2
    """A control jump larger than this share of the control range 2 u_max, between two
    intervals of one phase, marks a switch (bang-bang, or the entry of a boundary arc)."""
    max_switches: int = 4
    trust: float = 0.5
    """Each split phase's duration may change by this share (+ 1 % of T)."""
    boundary_arc_slack: float = 2e-3
    """On a boundary arc (N at the margin) a piecewise-constant u cannot follow the arc's
    control, so N stays above the margin by O(h), a first-order loss. Such arcs (at
    least ``boundary_arc_intervals`` intervals in a row where N touches the margin,
    within this slack) become phases of their own, each of their intervals split in
    ``boundary_arc_split`` equal ones."""
    boundary_arc_intervals: int = 3
    boundary_arc_split: int = 2


@dataclass(frozen=True)
class ControlSettings:
    """The chattering measures of a piecewise-constant control (``ocp.profiles``)."""

    reversal_threshold: float = 0.05
    """Of 2 u_max: smaller wiggles of the control are not direction reversals."""


@dataclass(frozen=True)
class StageSettings:
    """The settings of every stage of the search, one frozen value each."""

    screen: ScreenSettings = field(default_factory=ScreenSettings)
    candidate: CandidateSettings = field(default_factory=CandidateSettings)
    policy: PolicySettings = field(default_factory=PolicySettings)
    align: AlignSettings = field(default_factory=AlignSettings)
    control: ControlSettings = field(default_factory=ControlSettings)


SETTINGS = StageSettings()
"""The engine's settings (the module docstring)."""
