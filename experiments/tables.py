"""The paper's Tables 1 and 2 (and more) from campaign records, as markdown and CSV.

Everything here is a pure function of the records (``experiments.campaign``
JSON records; the planner's docs/statistics.md statistics are under ``record["stats"]``).

Conventions, as in the paper (section 6):

- a cell averages over the instances of a domain (mean; the headline figures
  in the report also give medians);
- a run stopped by a limit (``timeout``/``memout``, or ``censored``: not
  started after its ladder hit the limit on easier instances) counts with the
  time limit as its time ("we stop computation and take measurements until that
  moment"); the number in brackets counts such runs;
- *Overall time* is the run's ``time_total_s`` (precomputation included, as
  the paper included it), ``first`` from the ``--plans 1`` run and ``all``
  from the ``--plans all`` run; *low-level time* and *count* are the sums of
  ``time_s`` and ``distinct`` over the checks in the ``all`` run;
- *infeasible candidates* come from ``infeasible_first`` (``first`` run) and
  ``infeasible_all`` (``all`` run); a method without a post-checking level
  (PRE, INT, PRE/INT) generates none: 0;
- *feasible %* is the mean over instances of 100 x plans found / candidates
  of the ``all`` run;
- runs that ended in ``error`` are left out of the averages and counted in
  their own column.
"""

from __future__ import annotations

import csv
import io
import statistics
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments.campaign.grid import METHOD_BY_SLUG, METHODS
from experiments.campaign.outcomes import counted, finished, limited, partial_all, stats_of
from experiments.campaign.store import Record, atomic_write_text
from experiments.instances import header_counts

DOMAIN_TITLES = {"legged": "Legged Locomotion", "manipulation": "Robotic Manipulation", "hop": "Hop (test domain)"}
METHOD_ORDER = {m.slug: i for i, m in enumerate(METHODS)}


# ---------------------------------------------------------------- per-run figures


def run_time(rec: Record) -> float | None:
    """Overall time of a run (s): the limit for a limited run, else ``time_total_s`` (or wall)."""
    if limited(rec):
        return float(rec.get("limits", {}).get("timeout_s") or rec.get("wall_s") or 0.0)
    if not finished(rec):
        return None
    s = stats_of(rec)
    t = s.get("time_total_s")
    return float(t) if isinstance(t, (int, float)) else float(rec.get("wall_s") or 0.0)


def check_time(rec: Record) -> float | None:
    """Seconds spent in check functions (all checks)."""
    checks = stats_of(rec).get("checks")
    if not isinstance(checks, dict):
        return None
    return float(sum(float(c.get("time_s") or 0.0) for c in checks.values()))


def check_count(rec: Record) -> int | None:
    """Distinct check evaluations (all checks)."""
    checks = stats_of(rec).get("checks")
    if not isinstance(checks, dict):
        return None
    return int(sum(int(c.get("distinct") or 0) for c in checks.values()))


def has_post(method: str) -> bool:
    meth = METHOD_BY_SLUG.get(method)
    if meth is None:
        return True
    return "filt" in (meth.pure, meth.dependent) or "repl" in (meth.pure, meth.dependent)


def infeasible(rec: Record, which: str) -> int | None:
    """Infeasible candidates (``which``: first / all); 0 for methods without post-checking."""
    v = stats_of(rec).get(f"infeasible_{which}")
    if isinstance(v, int):
        return v
    if rec.get("kind") == "attachplan" and not has_post(str(rec.get("method"))) and stats_of(rec):
        return 0
    return None


def plans_found(rec: Record) -> int | None:
    v = stats_of(rec).get("plans_found")
    return int(v) if isinstance(v, int) else None


def feasible_pct(rec: Record) -> float | None:
    """100 x plans / candidates of a run (docs/statistics.md ``feasible_pct``, or recomputed)."""
    s = stats_of(rec)
    v = s.get("feasible_pct")
    if isinstance(v, (int, float)):
        return float(v)
    plans = plans_found(rec)
    if plans is None:
        return None
    cand = s.get("candidates_all")
    if isinstance(cand, int) and cand > 0:
        return 100.0 * plans / cand
    inf = infeasible(rec, "all")
    if inf is not None and plans + inf > 0:
        return 100.0 * plans / (plans + inf)
    return None


def peak_mb(rec: Record) -> float | None:
    v = rec.get("peak_mb")
    return float(v) if isinstance(v, (int, float)) else None


# ---------------------------------------------------------------- aggregation


def _mean(xs: Iterable[float | int | None]) -> float | None:
    vals = [float(x) for x in xs if x is not None]
    return statistics.fmean(vals) if vals else None


def _median(xs: Iterable[float | int | None]) -> float | None:
    vals = [float(x) for x in xs if x is not None]
    return statistics.median(vals) if vals else None


@dataclass(frozen=True)
class Row:
    """One method's figures in one (domain, backend) block of Tables 1 and 2."""

    domain: str
    backend: str
    method: str
    instances: int
    time_first: float | None
    limits_first: int
    time_all: float | None
    limits_all: int
    median_first: float | None
    median_all: float | None
    lowlevel_time_all: float | None
    lowlevel_count_all: float | None
    infeasible_first: float | None
    infeasible_all: float | None
    plans_all: float | None
    feasible_pct_all: float | None
    peak_mb_mean: float | None
    peak_mb_max: float | None
    errors: int
    solved_first: int
    solved_all: int

    @property
    def label(self) -> str:
        meth = METHOD_BY_SLUG.get(self.method)
        return meth.name if meth else self.method


def group(records: Iterable[Record]) -> dict[tuple[str, str, str], dict[str, list[Record]]]:
    """``(domain, backend, method) -> {plan_mode: [records]}``."""
    out: dict[tuple[str, str, str], dict[str, list[Record]]] = defaultdict(lambda: defaultdict(list))
    for r in records:
        out[(str(r["domain"]), str(r["backend"]), str(r["method"]))][str(r["plan_mode"])].append(r)
    return out


def make_row(domain: str, backend: str, method: str, by_mode: Mapping[str, Sequence[Record]]) -> Row:
    first = [r for r in by_mode.get("first", ()) if r.get("outcome") != "skipped"]
    all_ = [r for r in by_mode.get("all", ()) if r.get("outcome") != "skipped"]
    cf = [r for r in first if counted(r)]
    ca = [r for r in all_ if counted(r)]
    instances = len({r["instance"] for r in first + all_})
    return Row(
        domain=domain,
        backend=backend,
        method=method,
        instances=instances,
        time_first=_mean(run_time(r) for r in cf),
        limits_first=sum(limited(r) for r in first),
        time_all=_mean(run_time(r) for r in ca),
        limits_all=sum(limited(r) for r in all_),
        median_first=_median(run_time(r) for r in cf),
        median_all=_median(run_time(r) for r in ca),
        lowlevel_time_all=_mean(check_time(r) for r in ca),
        lowlevel_count_all=_mean(check_count(r) for r in ca),
        infeasible_first=_mean(infeasible(r, "first") for r in cf),
        infeasible_all=_mean(infeasible(r, "all") for r in ca),
        plans_all=_mean(plans_found(r) for r in ca),
        feasible_pct_all=_mean(feasible_pct(r) for r in ca),
        peak_mb_mean=_mean(peak_mb(r) for r in first + all_ if counted(r)),
        peak_mb_max=max((p for r in first + all_ if counted(r) and (p := peak_mb(r)) is not None), default=None),
        errors=sum(r.get("outcome") == "error" for r in first + all_),
        solved_first=sum(r.get("outcome") == "solved" for r in first),
        solved_all=sum(r.get("outcome") == "solved" and not partial_all(r) for r in all_),
    )


def rows(records: Iterable[Record]) -> list[Row]:
    """Rows of the attachplan runs, ordered by domain, backend, paper's method order."""
    recs = [r for r in records if r.get("kind", "attachplan") == "attachplan"]
    out = [make_row(d, b, m, modes) for (d, b, m), modes in group(recs).items()]
    return sorted(out, key=lambda r: (r.domain, r.backend, METHOD_ORDER.get(r.method, 99), r.method))


# ---------------------------------------------------------------- formatting


def fmt_num(x: float | None, digits: int = 1) -> str:
    if x is None:
        return "–"
    if abs(x) >= 100 or float(x).is_integer() and digits <= 1:
        return f"{x:.0f}"
    return f"{x:.{digits}f}"


def fmt_time(x: float | None, limits: int) -> str:
    if x is None:
        return "–"
    t = f"{x:.2f}" if x < 10 else f"{x:.1f}" if x < 100 else f"{x:.0f}"
    return f"{t} [{limits}]" if limits else t


def fmt_pct(x: float | None) -> str:
    if x is None:
        return "–"
    if 0 < x < 0.1:
        return "<0.1"
    return f"{x:.1f}"


def _md_table(header: Sequence[str], body: Sequence[Sequence[str]], align: str) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(":--" if a == "l" else "--:" for a in align) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return "\n".join(lines)


TABLE1_HEADER = ("Method", "n", "first (s)", "all (s)", "low-level time all (s)", "distinct checks all (#)",
                 "peak MB mean / max", "errors")
TABLE2_HEADER = ("Method", "infeasible first (#)", "infeasible all (#)", "plans found all (#)", "feasible all (%)")


def table1_markdown(block: Sequence[Row]) -> str:
    body = [
        (
            r.label,
            str(r.instances),
            fmt_time(r.time_first, r.limits_first),
            fmt_time(r.time_all, r.limits_all),
            fmt_num(r.lowlevel_time_all, 2),
            fmt_num(r.lowlevel_count_all),
            f"{fmt_num(r.peak_mb_mean)} / {fmt_num(r.peak_mb_max)}",
            str(r.errors) if r.errors else "",
        )
        for r in block
    ]
    return _md_table(TABLE1_HEADER, body, "lrrrrrrr")


def table2_markdown(block: Sequence[Row]) -> str:
    body = [
        (r.label, fmt_num(r.infeasible_first), fmt_num(r.infeasible_all), fmt_num(r.plans_all),
         fmt_pct(r.feasible_pct_all))
        for r in block
    ]
    return _md_table(TABLE2_HEADER, body, "lrrrr")


def headline_markdown(all_rows: Sequence[Row]) -> str:
    """Median time to first and all plans per domain, backend and method (solved counts beside)."""
    body = [
        (DOMAIN_TITLES.get(r.domain, r.domain), r.backend, r.label,
         f"{fmt_time(r.median_first, 0)} ({r.solved_first}/{r.instances})",
         f"{fmt_time(r.median_all, 0)} ({r.solved_all}/{r.instances})")
        for r in all_rows
    ]
    return _md_table(("domain", "backend", "method", "median first (s) (solved)", "median all (s) (solved)"), body,
                     "lllrr")


def blocks(all_rows: Sequence[Row]) -> dict[tuple[str, str], list[Row]]:
    out: dict[tuple[str, str], list[Row]] = defaultdict(list)
    for r in all_rows:
        out[(r.domain, r.backend)].append(r)
    return dict(out)


ROW_FIELDS = tuple(Row.__dataclass_fields__)


def rows_csv(all_rows: Sequence[Row]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(ROW_FIELDS)
    for r in all_rows:
        w.writerow(["" if getattr(r, f) is None else _csv_val(getattr(r, f)) for f in ROW_FIELDS])
    return buf.getvalue()


def _csv_val(v: Any) -> Any:
    return round(v, 4) if isinstance(v, float) else v


SUMMARY_FIELDS = ("key", "domain", "instance", "method", "backend", "plan_mode", "outcome", "time_s", "wall_s",
                  "time_first_s", "time_precompute_s", "horizon", "plans_found", "candidates_all", "infeasible_first",
                  "infeasible_all", "check_time_s", "distinct_checks", "peak_mb")


def summary_csv(records: Iterable[Record]) -> str:
    """One line per run: the figures the tables use (small enough to commit)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_FIELDS)
    for r in sorted(records, key=lambda r: r["key"]):
        s = stats_of(r)
        vals = [r["key"], r["domain"], r["instance"], r["method"], r["backend"], r["plan_mode"], r.get("outcome"),
                run_time(r), r.get("wall_s"), s.get("time_first_s"), s.get("time_precompute_s"), s.get("horizon"),
                plans_found(r), s.get("candidates_all"), s.get("infeasible_first"), s.get("infeasible_all"),
                check_time(r), check_count(r), peak_mb(r)]
        w.writerow(["" if v is None else _csv_val(v) for v in vals])
    return buf.getvalue()


# ---------------------------------------------------------------- consistency and peers


def plan_count_disagreements(records: Iterable[Record]) -> list[str]:
    """Instances where two finished ``all`` runs (any method, backend) found different plan counts.

    Only runs that finished (``solved`` / ``unsolvable``) and stayed below the
    plan cap are compared: they claim to have found every feasible plan.  The
    count in a generated instance's header comment joins the comparison as
    ``generator``.
    """
    counts: dict[tuple[str, str], dict[str, int]] = defaultdict(dict)
    for r in records:
        if r.get("plan_mode") != "all" or not finished(r):
            continue
        n = plans_found(r)
        cap = r.get("limits", {}).get("max_plans")
        if n is None or (cap is not None and n >= cap):
            continue
        by = counts[(str(r["domain"]), str(r["instance"]))]
        by[f"{r['method']}/{r['backend']}"] = n
        expected = generator_count(str(r.get("problem_file", "")))
        if expected is not None and (cap is None or expected < cap):
            by["generator"] = expected
    out = []
    for (dom, inst), by in sorted(counts.items()):
        if len(set(by.values())) > 1:
            out.append(f"{dom}/{inst}: " + ", ".join(f"{k}={v}" for k, v in sorted(by.items())))
    return out


def generator_count(problem_file: str) -> int | None:
    """The number of shortest plans a generated instance's header comment states."""
    counts = header_counts(problem_file)
    return counts[1] if counts else None


def consistency_markdown(records: Sequence[Record]) -> str:
    """Plans found per instance by every finished ``all`` run (the same-set oracle, docs/levels.md, by count).

    The ``generator`` column is the count stated in the instance's header
    comment (the generators' own exhaustive search), when there is one.
    """
    table: dict[tuple[str, str], dict[str, str]] = defaultdict(dict)
    cols: set[str] = set()
    for r in records:
        if r.get("plan_mode") != "all":
            continue
        expected = generator_count(str(r.get("problem_file", "")))
        if expected is not None:
            cols.add("generator")
            table[(str(r["domain"]), str(r["instance"]))]["generator"] = str(expected)
        col = f"{METHOD_BY_SLUG[r['method']].name if r['method'] in METHOD_BY_SLUG else r['method']}/{r['backend']}"
        cols.add(col)
        n = plans_found(r)
        cell = (str(n) if finished(r) and n is not None else
                f"{n} (limit)" if partial_all(r) else str(r.get("outcome")))
        table[(str(r["domain"]), str(r["instance"]))][col] = cell
    if not table:
        return "(no all-plans runs)"
    order = sorted(cols, key=lambda c: (c != "generator", c.startswith("peer:"), c))
    body = [(f"{d}/{i}", *[by.get(c, "") for c in order]) for (d, i), by in sorted(table.items())]
    return _md_table(("instance", *order), body, "l" + "r" * len(order))


@dataclass(frozen=True)
class PeerRow:
    domain: str
    peer: str
    compare_to: str
    plan_mode: str
    instances: int
    peer_solved: int
    ours_solved: int
    peer_median: float | None
    ours_median: float | None
    ratio_median: float | None
    """Median over instances both solved of peer time / our time (> 1: we are faster)."""
    skipped: int
    note: str


def peer_rows(records: Sequence[Record]) -> list[PeerRow]:
    ours = {r["key"]: r for r in records if r.get("kind", "attachplan") == "attachplan"}
    groups: dict[tuple[str, str, str, str], list[Record]] = defaultdict(list)
    for r in records:
        if r.get("kind") == "peer":
            for cmp in str(r.get("compare_to") or "").split(","):
                groups[(str(r["domain"]), str(r["peer"]), cmp, str(r["plan_mode"]))].append(r)
    out = []
    for (dom, peer, cmp, pm), recs in sorted(groups.items()):
        pairs = []
        peer_times, our_times = [], []
        ours_solved = 0
        for r in recs:
            mine = ours.get(f"{dom}/{r['instance']}/{cmp}/{pm}")
            pt = run_time(r) if r.get("outcome") == "solved" else None
            ot = run_time(mine) if mine is not None and mine.get("outcome") == "solved" else None
            ours_solved += ot is not None
            if pt is not None:
                peer_times.append(pt)
            if ot is not None:
                our_times.append(ot)
            if pt is not None and ot is not None and ot > 0:
                pairs.append(pt / ot)
        skipped = [r for r in recs if r.get("outcome") == "skipped"]
        note = ""
        if skipped:
            note = str(skipped[0].get("stderr_tail", "")).strip().splitlines()[-1:][0] if str(
                skipped[0].get("stderr_tail", "")).strip() else "skipped"
        out.append(PeerRow(dom, peer, cmp, pm, len({r["instance"] for r in recs}),
                           sum(r.get("outcome") == "solved" for r in recs), ours_solved,
                           _median(peer_times), _median(our_times), _median(pairs), len(skipped), note))
    return out


def peers_markdown(prs: Sequence[PeerRow]) -> str:
    if not prs:
        return "(no peer runs)"
    body = [
        (p.domain, p.peer, p.compare_to, p.plan_mode, f"{p.peer_solved}/{p.instances}",
         f"{p.ours_solved}/{p.instances}", fmt_time(p.peer_median, 0), fmt_time(p.ours_median, 0),
         "–" if p.ratio_median is None else f"{p.ratio_median:.2f}", p.note[:80])
        for p in prs
    ]
    return _md_table(("domain", "peer", "vs ours", "plans", "peer solved", "ours solved", "peer median (s)",
                      "ours median (s)", "median ratio peer/ours", "note"), body, "llllrrrrrl")


# ---------------------------------------------------------------- the document


def markdown(records: Sequence[Record], *, profile: str = "", notes: Sequence[str] = ()) -> str:
    all_rows = rows(records)
    parts = [f"# Results{f' ({profile} profile)' if profile else ''}", ""]
    limits = {tuple(sorted(r.get("limits", {}).items())) for r in records}
    for lim in sorted(limits):
        d = dict(lim)
        parts.append(f"Limits per run: {d.get('timeout_s')} s wall clock, {d.get('memory_mb')} MB address space, "
                     f"at most {d.get('max_plans')} plans.")
    parts.append("Times are means over instances; a run stopped by a limit counts with the limit as its time, and "
                 "the bracket counts such runs (as in the paper). Low-level figures are sums over checks of the "
                 "`--plans all` run.")
    censored: dict[tuple[str, str], int] = defaultdict(int)
    for r in records:
        if r.get("outcome") == "censored":
            censored[(str(r.get("domain")), str(r.get("backend")))] += 1
    if censored:
        parts.append("")
        parts.append("Censored runs (not started: the same method, backend and plan mode had hit the limit on "
                     "consecutive easier instances; counted as limited, in the brackets): "
                     + ", ".join(f"{d}/{b} {n}" for (d, b), n in sorted(censored.items())) + ".")
    parts.append("")
    for (dom, backend), block in blocks(all_rows).items():
        title = DOMAIN_TITLES.get(dom, dom)
        parts += [f"## {title} — backend {backend}", "", "Table 1 (efficiency)", "", table1_markdown(block), "",
                  "Table 2 (solution quality)", "", table2_markdown(block), ""]
    parts += ["## Headline: medians over instances (limited runs at the limit)", "", headline_markdown(all_rows), ""]
    parts += ["## Peers", "", peers_markdown(peer_rows(records)), ""]
    parts += ["## Plans found per instance (all-plans runs)", "", consistency_markdown(records), ""]
    dis = plan_count_disagreements(records)
    parts += ["Disagreements between finished runs: " + ("none" if not dis else ""), *[f"- {d}" for d in dis], ""]
    if notes:
        parts += ["## Left out", "", *[f"- {n}" for n in notes], ""]
    return "\n".join(parts)


def write_all(
    records: Sequence[Record], directory: Path, *, profile: str = "", notes: Sequence[str] = ()
) -> list[Path]:
    """Write tables.md, table.csv (Tables 1+2 rows), peers.csv and summary.csv into ``directory``."""
    all_rows = rows(records)
    out = {
        directory / "tables.md": markdown(records, profile=profile, notes=notes),
        directory / "table.csv": rows_csv(all_rows),
        directory / "summary.csv": summary_csv(records),
        directory / "peers.csv": _peers_csv(peer_rows(records)),
    }
    for path, text in out.items():
        atomic_write_text(path, text)
    return list(out)


def _peers_csv(prs: Sequence[PeerRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    fields = tuple(PeerRow.__dataclass_fields__)
    w.writerow(fields)
    for p in prs:
        w.writerow(["" if getattr(p, f) is None else _csv_val(getattr(p, f)) for f in fields])
    return buf.getvalue()
