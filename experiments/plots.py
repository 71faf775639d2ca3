"""Plots of a campaign (matplotlib, Agg backend; PNG and PDF).

Per domain:

- ``time_<domain>``: overall time per instance and method (log scale), one
  panel per backend x plan mode; runs stopped by a limit are drawn at the
  limit with an ``x``;
- ``cactus_<domain>``: instances solved against time per method (the usual
  cactus plot: the k-th point is the k-th fastest solved instance);
- ``checks_<domain>``: distinct check evaluations of the all-plans runs (mean
  over instances), one bar per method, backend and check (log scale).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from experiments.campaign.grid import METHOD_BY_SLUG  # noqa: E402
from experiments.campaign.store import Record  # noqa: E402
from experiments.tables import DOMAIN_TITLES, METHOD_ORDER, finished, limited, run_time, stats_of  # noqa: E402

MARKERS = "osD^v<>Ph*"
DPI = 80


def _label(method: str) -> str:
    m = METHOD_BY_SLUG.get(method)
    return m.name if m else method


def _ours(records: Sequence[Record], domain: str) -> list[Record]:
    return [r for r in records if r["domain"] == domain and r.get("kind", "attachplan") == "attachplan"]


def _methods(recs: Sequence[Record]) -> list[str]:
    return sorted({str(r["method"]) for r in recs}, key=lambda m: (METHOD_ORDER.get(m, 99), m))


def _panels(recs: Sequence[Record]) -> list[tuple[str, str]]:
    backends = sorted({str(r["backend"]) for r in recs})
    modes = [m for m in ("first", "all") if any(r["plan_mode"] == m for r in recs)]
    return [(b, pm) for b in backends for pm in modes]


def _save(fig: plt.Figure, base: Path) -> list[Path]:
    base.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in ("png", "pdf"):
        p = base.with_suffix("." + ext)
        fig.savefig(p, dpi=DPI, bbox_inches="tight")
        out.append(p)
    plt.close(fig)
    return out


def time_plot(records: Sequence[Record], domain: str, out: Path) -> list[Path]:
    recs = _ours(records, domain)
    panels = _panels(recs)
    if not panels:
        return []
    instances = sorted({str(r["instance"]) for r in recs}, key=lambda s: (len(s), s))
    xi = {inst: i for i, inst in enumerate(instances)}
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False, sharey=True)
    for ax, (backend, pm) in zip(axes[0], panels):
        for k, meth in enumerate(_methods(recs)):
            sel = [r for r in recs if r["backend"] == backend and r["plan_mode"] == pm and r["method"] == meth]
            pts = sorted((xi[str(r["instance"])], run_time(r), limited(r)) for r in sel if run_time(r) is not None)
            if not pts:
                continue
            off = (k - 3) * 0.06
            xs = [p[0] + off for p in pts]
            ys = [max(p[1] or 0.0, 1e-3) for p in pts]
            line, = ax.plot(xs, ys, marker=MARKERS[k % len(MARKERS)], linestyle="-", linewidth=0.8, markersize=4,
                            label=_label(meth), color=f"C{k}")
            lx = [x for x, p in zip(xs, pts) if p[2]]
            ly = [y for y, p in zip(ys, pts) if p[2]]
            if lx:
                ax.plot(lx, ly, "x", color=line.get_color(), markersize=9, markeredgewidth=2)
        ax.set_yscale("log")
        ax.set_title(f"{backend}, {pm} plan{'s' if pm == 'all' else ''}", fontsize=9)
        ax.set_xticks(range(len(instances)))
        ax.set_xticklabels(instances, rotation=60, fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("overall time (s, log)")
    axes[0][-1].legend(fontsize=7, loc="best")
    fig.suptitle(f"{DOMAIN_TITLES.get(domain, domain)}: time per instance (x = stopped by a limit)", fontsize=10)
    return _save(fig, out / f"time_{domain}")


def cactus_plot(records: Sequence[Record], domain: str, out: Path) -> list[Path]:
    recs = _ours(records, domain)
    panels = _panels(recs)
    if not panels:
        return []
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.4), squeeze=False, sharey=True,
                             sharex=True)
    for ax, (backend, pm) in zip(axes[0], panels):
        for k, meth in enumerate(_methods(recs)):
            sel = [r for r in recs if r["backend"] == backend and r["plan_mode"] == pm and r["method"] == meth]
            times = sorted(t for r in sel if finished(r) and (t := run_time(r)) is not None)
            if not times:
                continue
            ax.step([max(t, 1e-3) for t in times], range(1, len(times) + 1), where="post",
                    marker=MARKERS[k % len(MARKERS)], markersize=3, color=f"C{k}")
        ax.set_xscale("log")
        ax.yaxis.get_major_locator().set_params(integer=True)
        ax.set_title(f"{backend}, {pm}", fontsize=9)
        ax.set_xlabel("time (s, log)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("instances solved")
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=f"C{k}", marker=MARKERS[k % len(MARKERS)], markersize=4, label=_label(meth))
               for k, meth in enumerate(_methods(recs))]
    fig.legend(handles=handles, fontsize=7, loc="center right", bbox_to_anchor=(1.0, 0.5))
    fig.subplots_adjust(right=0.9)
    fig.suptitle(f"{DOMAIN_TITLES.get(domain, domain)}: cactus", fontsize=10)
    return _save(fig, out / f"cactus_{domain}")


def checks_plot(records: Sequence[Record], domain: str, out: Path) -> list[Path]:
    recs = [r for r in _ours(records, domain) if r["plan_mode"] == "all" and stats_of(r).get("checks")]
    if not recs:
        return []
    methods = _methods(recs)
    backends = sorted({str(r["backend"]) for r in recs})
    checks = sorted({c for r in recs for c in stats_of(r)["checks"]})
    sums: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    for r in recs:
        for c in checks:
            sums[(str(r["method"]), str(r["backend"]), c)].append(
                float(stats_of(r)["checks"].get(c, {}).get("distinct") or 0))
    series = [(b, c) for b in backends for c in checks]
    fig, ax = plt.subplots(figsize=(0.5 * len(methods) * len(series) + 2.5, 3.4))
    width = 0.8 / max(1, len(series))
    for si, (backend, c) in enumerate(series):
        vals = [(sum(v) / len(v)) if (v := sums.get((m, backend, c))) else 0.0 for m in methods]
        xs = [i + (si - (len(series) - 1) / 2) * width for i in range(len(methods))]
        ax.bar(xs, vals, width * 0.92, label=f"{c} ({backend})", color=f"C{checks.index(c)}",
               hatch=("" if backends.index(backend) == 0 else "//"), alpha=0.9 if backends.index(backend) == 0 else 0.5,
               edgecolor="black", linewidth=0.3)
    ax.set_xticks(range(len(methods)))
    ax.set_xticklabels([_label(m) for m in methods], fontsize=8)
    ax.set_yscale("symlog", linthresh=1)
    ax.set_ylim(0, max([1.0, *[sum(v) / len(v) for v in sums.values() if v]]) * 3)
    ax.set_ylabel("distinct checks, all plans (mean)")
    ax.legend(fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    ax.set_title(f"{DOMAIN_TITLES.get(domain, domain)}: distinct check evaluations", fontsize=10)
    return _save(fig, out / f"checks_{domain}")


def write_all(records: Sequence[Record], out: Path) -> list[Path]:
    """Every plot for every domain in ``records``; returns the files written."""
    written: list[Path] = []
    for domain in sorted({str(r["domain"]) for r in records}):
        written += time_plot(records, domain, out)
        written += cactus_plot(records, domain, out)
        written += checks_plot(records, domain, out)
    return written
