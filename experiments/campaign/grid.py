"""The experiment grid: domains x instances x methods x backends x plan modes.

A *method* is the paper's name for an assignment of integration levels to the
checks of a domain (Tables 1 and 2 of the paper).  Methods are defined by the
*kind* of each check, so the same table serves every domain:

==========  ===============  ========================  ==========================
method      pure checks      state-dependent checks    applies when
==========  ===============  ========================  ==========================
FILT        filt             filt                      always
REPL        repl             repl                      always
PRE         pre              --                        no state-dependent check
INT         int              int                       always
PRE/FILT    pre              filt                      both kinds present
PRE/REPL    pre              repl                      both kinds present
PRE/INT     pre              int                       both kinds present
==========  ===============  ========================  ==========================

Legged locomotion has one pure check (L_leg, ``reachable``) and one
state-dependent check (L_bal, ``balanced``), so it gets FILT, REPL, INT and
the three PRE/X combinations -- exactly the rows of the paper's tables (PRE
alone is impossible: L_bal cannot be precomputed).  Robotic manipulation has
two pure checks (L_rob, L_pay), so it gets FILT, REPL, PRE and INT with both
checks at the same level, again the paper's rows.

A :class:`RunSpec` is one process: one domain, instance, method, backend and
plan mode (``first`` = ``--plans 1``, ``all`` = ``--plans all``).  Its
:attr:`RunSpec.key` names it uniquely; the campaign skips keys already done.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from attachplan.registry import with_capability
from experiments import peers as peer_registry

ROOT = Path(__file__).resolve().parents[2]
"""The project checkout (the directory holding ``attachplan/`` and ``pddl/``)."""

PLAN_MODES = ("first", "all")
BACKENDS = tuple(with_capability("scales"))
"""The backends of the grid: every registered one fit for real problems (attachplan.registry)."""


@dataclass(frozen=True)
class Method:
    """A row of the paper's tables: the level of pure and of state-dependent checks."""

    name: str
    """Display name, as in the paper (``PRE/INT``)."""
    pure: str
    """Level of every pure check."""
    dependent: str | None
    """Level of every state-dependent check; None: the method has none to give."""

    @property
    def slug(self) -> str:
        """File- and key-safe name (``pre-int``)."""
        return self.name.lower().replace("/", "-")

    def applies(self, kinds: Mapping[str, bool]) -> bool:
        """Whether the method is defined for checks ``{name: state_dependent}``."""
        has_dep = any(kinds.values())
        has_pure = not all(kinds.values())
        if self.dependent is None:
            return not has_dep
        if self.pure != self.dependent:
            return has_dep and has_pure
        return True

    def modes(self, kinds: Mapping[str, bool]) -> dict[str, str]:
        """``{check: level}`` for a domain's checks (``kinds``: name -> state-dependent)."""
        out: dict[str, str] = {}
        for check, dep in sorted(kinds.items()):
            level = self.dependent if dep else self.pure
            assert level is not None, f"{self.name} does not apply to state-dependent check {check}"
            out[check] = level
        return out


METHODS: tuple[Method, ...] = (
    Method("FILT", "filt", "filt"),
    Method("REPL", "repl", "repl"),
    Method("PRE", "pre", None),
    Method("INT", "int", "int"),
    Method("PRE/FILT", "pre", "filt"),
    Method("PRE/REPL", "pre", "repl"),
    Method("PRE/INT", "pre", "int"),
)
"""Every method, in the paper's row order."""

METHOD_BY_SLUG = {m.slug: m for m in METHODS}


def methods_for(kinds: Mapping[str, bool]) -> list[Method]:
    """The methods that apply to a domain with checks ``{name: state_dependent}``."""
    return [m for m in METHODS if m.applies(kinds)]


@dataclass(frozen=True)
class DomainSpec:
    """A benchmark domain: its directory under ``pddl/`` and the instances used."""

    name: str
    """Short name used in keys and tables (``legged``)."""
    title: str
    """Display name (``Legged Locomotion``)."""
    directory: Path
    instances: int | tuple[str, ...] | None = None
    """None: every instance; an int: the first N (sorted); a tuple: these stems."""
    options: tuple[str, ...] = ()
    """Extra ``attachplan solve`` options of every run (``("--parallel",)``: ∀-step plans)."""
    backends: tuple[str, ...] | None = None
    """The backends that can run these options (None: the profile's)."""

    @property
    def domain_file(self) -> Path:
        return self.directory / "domain.pddl"

    def all_instances(self) -> list[Path]:
        """Every problem file of the domain (``*.pddl`` except domain files), sorted."""
        if not self.directory.is_dir():
            return []
        files = [
            p
            for p in self.directory.rglob("*.pddl")
            if not p.name.startswith("domain")
        ]
        return sorted(files, key=lambda p: (len(p.stem), p.stem, str(p)))

    def selected_instances(self) -> list[Path]:
        files = self.all_instances()
        if self.instances is None:
            return files
        if isinstance(self.instances, int):
            return files[: self.instances]
        wanted = set(self.instances)
        return [p for p in files if p.stem in wanted]


@dataclass(frozen=True)
class Profile:
    """A named campaign configuration."""

    name: str
    domains: tuple[DomainSpec, ...]
    timeout_s: float
    memory_mb: int
    backends: tuple[str, ...] = BACKENDS
    plan_modes: tuple[str, ...] = PLAN_MODES
    max_plans: int = 10000
    peers: tuple[str, ...] = ("hexlite", "up-if", "fd-oracle")
    description: str = ""
    methods: tuple[str, ...] | None = None
    """Method slugs to run (None: every method that applies)."""
    censor_after: int = 0
    """0: run every run; N: stop a ladder (domain, method, backend, plan mode, climbed in order of H*)
    after N consecutive runs at a limit and record its harder runs as ``censored``
    (see :func:`experiments.campaign.runner.run_all`)."""


def _domain(name: str, title: str, instances: int | tuple[str, ...] | None) -> DomainSpec:
    return DomainSpec(name, title, ROOT / "pddl" / name, instances)


def _parallel(name: str, title: str, instances: int | tuple[str, ...] | None) -> DomainSpec:
    """The instances of ``pddl/<name>`` solved for ∀-step parallel plans (``--parallel``: the asp backend only)."""
    return DomainSpec(f"{name}-parallel", f"{title} (∀-step parallel)", ROOT / "pddl" / name, instances,
                      options=("--parallel",), backends=("asp",))


PAPER_LEGGED = ("p21", "p22", "p23", "p24", "p25")
"""The paper-size legged instances (the CM crosses most of the grid: H* 17-26, parallel H* 12-20)."""
PAPER_MANIPULATION = ("p11", "p12", "p13", "p14", "p15", "p16")
"""The paper-size manipulation instances (two rods, H* 14-20, hundreds of shortest plans)."""


PAPER_GO1 = ("p05", "p06", "p07", "p08", "p09")
"""The paper-size Go1 instances (H* 15-20, issue 31), counted by generate_legged --search planner."""
PAPER_PANDA = ("p05", "p06", "p07", "p08", "p09")
"""The paper-size two-Panda instances (H* 14-18, two rods)."""


PROFILES: dict[str, Profile] = {
    "quick": Profile(
        "quick",
        (_domain("legged", "Legged Locomotion", 2), _domain("manipulation", "Robotic Manipulation", 2)),
        timeout_s=15.0,
        memory_mb=3072,
        peers=(),
        description="the two easiest instances of each domain, 15 s and 3 GB per run, no peers (~9 min on 2 cores)",
    ),
    "peers": Profile(
        "peers",
        (_domain("legged", "Legged Locomotion", 2), _domain("manipulation", "Robotic Manipulation", 2)),
        timeout_s=120.0,
        memory_mb=4096,
        methods=("int", "repl"),
        description="the quick instances, INT and REPL on both backends and every peer, 120 s per run (~25 min)",
    ),
    "medium": Profile(
        "medium",
        (_domain("legged", "Legged Locomotion", 5), _domain("manipulation", "Robotic Manipulation", 3)),
        timeout_s=30.0,
        memory_mb=4096,
        description="the 5 easiest legged and 3 easiest manipulation instances, 30 s and 4 GB per run (~30-60 min)",
    ),
    "full": Profile(
        "full",
        (_domain("legged", "Legged Locomotion", 20), _domain("manipulation", "Robotic Manipulation", 10)),
        timeout_s=60.0,
        memory_mb=8192,
        censor_after=2,
        description="the paper's 20 legged and 10 manipulation instances (p01-p20, p01-p10; the paper-size ones "
                    "are the paper profile's), every method, both backends, every peer; 60 s and 8 GB per run; "
                    "a ladder (domain, method, backend, plan mode, in order of H*) stops after 2 consecutive "
                    "limits and its harder runs are recorded as censored (65 min on 2 cores; --timeout 7200 "
                    "--censor-after 0: the paper's 2 h limit, every run run)",
    ),
    "paper": Profile(
        "paper",
        (
            _domain("legged", "Legged Locomotion", None),
            _parallel("legged", "Legged Locomotion", PAPER_LEGGED),
            _domain("manipulation", "Robotic Manipulation", None),
            _domain("legged-go1", "Legged Locomotion, Go1", None),
            _domain("manipulation-panda", "Robotic Manipulation, two Pandas", None),
        ),
        timeout_s=7200.0,
        memory_mb=8192,
        peers=(),
        censor_after=0,
        description="the paper's protocol: every instance (the paper-size ones and the ∀-step parallel legged "
                    "runs included), the light and the real-robot checks, every method, both backends, up to "
                    "10000 plans; 2 h and 8 GB per run, every run run (--timeout lowers the limit; days on 2 cores)",
    ),
    "two-hours": Profile(
        "two-hours",
        (
            _domain("legged", "Legged Locomotion", ("p01", "p08", "p14", "p20", "p21")),
            _parallel("legged", "Legged Locomotion", ("p21", "p22")),
            _domain("manipulation", "Robotic Manipulation", ("p01", "p05", "p07", "p11")),
            _domain("legged-go1", "Legged Locomotion, Go1", ("p01", "p02")),
            _domain("manipulation-panda", "Robotic Manipulation, two Pandas", ("p01", "p02")),
        ),
        timeout_s=45.0,
        memory_mb=4096,
        peers=(),
        censor_after=2,
        description="a slice of the paper profile that finishes within about two hours on 2 cores: 288 runs, "
                    "45 s and 4 GB each (1.8 h if every run hit the limit), ladders censored after 2 "
                    "consecutive limits; light and real-robot checks, paper-size and parallel instances",
    ),
    "robots-paper": Profile(
        "robots-paper",
        (
            _domain("legged-go1", "Legged Locomotion, Go1", PAPER_GO1),
            _domain("manipulation-panda", "Robotic Manipulation, two Pandas", PAPER_PANDA),
        ),
        timeout_s=150.0,
        memory_mb=6144,
        peers=(),
        censor_after=1,
        description="the real-robot checks at the paper's length (issue 31): Go1 p05-p09 and Panda p05-p09, "
                    "every method of the paper's tables, both backends, first plan and all plans; 150 s and "
                    "6 GB per run (INT all plans needs up to 130 s), a ladder (in order of H*) censored after "
                    "its first limit, so that it ends in about two hours on one worker",
    ),
    "smoke": Profile(
        "smoke",
        (DomainSpec("hop", "Hop (test domain)", ROOT / "tests" / "data" / "hop", None),),
        timeout_s=20.0,
        memory_mb=2048,
        peers=(),
        description="the tiny hop test domain: exercises the machinery in seconds",
    ),
    "tiny": Profile(
        "tiny",
        (_domain("legged", "Legged Locomotion", ("p01",)), _domain("manipulation", "Robotic Manipulation", ("p01",))),
        timeout_s=30.0,
        memory_mb=3072,
        backends=("asp",),
        methods=("int", "repl"),
        peers=(),
        description="p01 of each domain, INT and REPL on asp: 8 real runs of 1-2 s each (the Dask tests' profile)",
    ),
}


@dataclass(frozen=True)
class RunSpec:
    """One planner process of the campaign."""

    domain: str
    instance: str
    method: str
    """Method slug (``pre-int``) or, for a peer, ``peer:NAME``."""
    backend: str
    """``asp`` / ``search``, or the peer's name."""
    plan_mode: str
    domain_file: str
    problem_file: str
    modes: tuple[tuple[str, str], ...] = ()
    """``(check, level)`` pairs passed as ``--mode check=level``."""
    options: tuple[str, ...] = ()
    """Further ``attachplan solve`` options (the domain's: ``--parallel``)."""
    peer: str | None = None
    compare_to: str | None = None
    """For a peer: the key suffix ``method/backend`` of the attachplan run it is compared with."""

    @property
    def key(self) -> str:
        return f"{self.domain}/{self.instance}/{self.method}/{self.backend}/{self.plan_mode}"

    @property
    def is_peer(self) -> bool:
        return self.peer is not None


@dataclass(frozen=True)
class Grid:
    """The runs of a campaign and what was left out (with why)."""

    runs: tuple[RunSpec, ...]
    notes: tuple[str, ...] = field(default=())


def check_kinds(domain_file: Path) -> dict[str, bool]:
    """``{check: state_dependent}`` of a domain file (parsed and checked)."""
    from attachplan.checker import load_domain

    info = load_domain(domain_file)
    return {name: decl.state_dependent for name, decl in info.checks.items()}


def build_grid(
    profile: Profile,
    *,
    methods: Sequence[str] | None = None,
    backends: Sequence[str] | None = None,
    plan_modes: Sequence[str] | None = None,
    domains: Sequence[str] | None = None,
    peers: Iterable[str] | None = None,
) -> Grid:
    """Expand a profile (optionally narrowed) into runs, attachplan runs first."""
    runs: list[RunSpec] = []
    notes: list[str] = []
    use_backends = tuple(backends or profile.backends)
    use_modes = tuple(plan_modes or profile.plan_modes)
    use_peers = tuple(profile.peers if peers is None else peers)
    methods = methods or profile.methods
    for dom in profile.domains:
        if domains and dom.name not in domains:
            continue
        if not dom.domain_file.is_file():
            notes.append(f"domain {dom.name}: {dom.domain_file} is missing; skipped")
            continue
        instances = dom.selected_instances()
        if not instances:
            notes.append(f"domain {dom.name}: no instances in {dom.directory}; skipped")
            continue
        kinds = check_kinds(dom.domain_file)
        dom_backends = tuple(b for b in use_backends if dom.backends is None or b in dom.backends)
        if len(dom_backends) < len(use_backends):
            left = ", ".join(b for b in use_backends if b not in dom_backends)
            notes.append(f"domain {dom.name}: {' '.join(dom.options)} is not for backend {left}; left out")
        for meth in methods_for(kinds):
            if methods and meth.slug not in methods:
                continue
            modes = tuple(meth.modes(kinds).items())
            for inst in instances:
                for backend in dom_backends:
                    for pm in use_modes:
                        runs.append(
                            RunSpec(dom.name, inst.stem, meth.slug, backend, pm, str(dom.domain_file), str(inst),
                                    modes, options=dom.options)
                        )
        if dom.options and use_peers:
            notes.append(f"domain {dom.name}: the peers do not take {' '.join(dom.options)}; left out")
            continue
        for peer_name in use_peers:
            peer = peer_registry.PEERS[peer_name]
            reason = peer.unsupported(dom.name, kinds)
            if reason:
                notes.append(f"peer {peer_name} on {dom.name}: {reason}; skipped")
                continue
            for inst in instances:
                for pm in use_modes:
                    runs.append(
                        RunSpec(
                            dom.name,
                            inst.stem,
                            f"peer:{peer_name}",
                            peer_name,
                            pm,
                            str(dom.domain_file),
                            str(inst),
                            peer=peer_name,
                            compare_to=peer.compare_to,
                        )
                    )
    return Grid(tuple(runs), tuple(notes))
