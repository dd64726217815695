#!/usr/bin/python3
"""Figures from raycurve reports (PNG, matplotlib).

usage: reports/plot.py [--out DIR] REPORT.json [REPORT.json ...]

From whatever sections the reports hold (a thesis sweep and a suite run can be given together):
  thesis_fig3_1.png      misses per filter application vs cache size, brain, straight rays, direct mapped,
                         one panel per filter, one line per layout (the thesis's Figure 3.1)
  thesis_fig3_3.png      the same per volume (rows) and associativity (columns), trilinear (Figure 3.3)
  thesis_fig3_4.png      per ray model (columns) and volume (rows), trilinear, 4 ways (Figure 3.4)
  thesis_study.png       a density study (run --sweep thesis --study density): each claim's verdict
                         (holds, in direction only, does not hold) against the ray spacing, and against
                         the bend angle and the steps between random turns where the study varied them
  speed_vs_error.png     set sampling: error and speed-up per fraction; renderer: time vs image RMSE
                         per filter, each point a step size (a pooled report: bars over the
                         runs' speed-ups and times)
  simulated_vs_measured.png  per experiment, measured L1 demand misses, L1 fills and L2 demand misses
                         against the simulated L1 and L2 misses, each layout's median ratio in the
                         legend (or, without counters, the reason they are missing)
  ns_per_sample.png      median ns/sample per layout, per filter and ray model
  repetitions.png        each experiment's repetitions over its own median, per scene, in the order
                         taken, with each round robin's pass factors: how far the machine drifted
  cost_model.png         the calibrated cost model: per filter and layout, the share of time that is
                         addressing and arithmetic (the fitted ns per sample) and memory (the misses at
                         the latencies chased on that machine: an upper bound; darker, at the floor of
                         the overlapped chases: a lower one; a black tick, with each level's cost
                         fitted within that bracket)
With several runs (reports with results), each run's figures above are named after its report
(speed_vs_error-<name>.png, ...), and
  compare.png            each run after the first against the first, experiment by experiment, grouped by
                         scene and layout: the median time's ratio B/A and, where both measured them, the
                         L1 demand misses', filled where beyond the larger spread of the two and 5% (as
                         raycurve compare judges them), each layout's median ratio in the legend; and
                         the cost models' free fit, each filter and layout's ns per sample B/A, filled
                         beyond two standard errors of the difference and 5%; and their calibrated
                         fit's the same, never filled (its costs have no standard errors)
DIR defaults to reports/figures/<first report's name>/. Prints the files written. Each report is first
checked against reports/schema.json (as reports/validate.py does, where python3-jsonschema is installed).
Exit status 1 for a report that cannot be read or is not valid, 2 for bad usage.
"""
import json
import os
import pathlib
import statistics
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

LAYOUT_STYLE = {
    "scanline": ("tab:red", "o"),
    "morton": ("tab:blue", "s"),
    "hilbert": ("tab:green", "^"),
    "bricked": ("tab:purple", "D"),
}


def kib(n):
    return f"{n // 1024}K" if n < 1 << 20 else f"{n >> 20}M"


def thesis_panel(ax, rows, title):
    by_layout = defaultdict(list)
    for r in rows:
        by_layout[r["layout"]].append((r["cache_bytes"], r["misses_per_filter_application"]))
    for layout, pts in sorted(by_layout.items()):
        pts.sort()
        color, marker = LAYOUT_STYLE.get(layout, ("black", "x"))
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=marker, color=color, label=layout, lw=1.2, ms=4)
    ax.set_xscale("log", base=2)
    sizes = sorted({r["cache_bytes"] for r in rows})
    if sizes:
        ax.set_xticks(sizes)
        ax.set_xticklabels([kib(s) for s in sizes], rotation=45, fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)


def select(rows, **kw):
    return [r for r in rows if all(r.get(k) == v for k, v in kw.items())]


def image_note(thesis):
    """The images' size as a figure's note says it: the ray spacing, or the one size of older reports."""
    if thesis.get("ray_spacing") is not None:
        s = thesis["ray_spacing"]
        return f"rays {s:g} voxel{'' if s == 1 else 's'} apart"
    if "images" in thesis and thesis["images"]:
        sizes = sorted({tuple(v) for v in thesis["images"].values()})
        return ", ".join(f"{w}x{h}" for w, h in sizes) + " images"
    return f"{thesis['image'][0]}x{thesis['image'][1]} images"


VERDICT_STYLE = {
    "holds": ("tab:green", "o", "holds"),
    "direction_only": ("tab:orange", "s", "in direction only"),
    "does_not_hold": ("tab:red", "X", "does not hold"),
    None: ("lightgray", ".", "not judged"),
}


def thesis_study_figure(study, out, written):
    claims = study["claims"]
    if not claims or not study["settings"]:
        return
    kinds = [k for k in ("spacing", "bend_degrees", "scatter_every") if any(v["varies"] == k for v in claims[0]["verdicts"])]
    title = {"spacing": "ray spacing (voxels)", "bend_degrees": f"bend per step (degrees), at spacing {study['model_spacing']:g}",
             "scatter_every": f"steps between random turns, at spacing {study['model_spacing']:g}"}
    fig, axes = plt.subplots(1, len(kinds), figsize=(3.2 + 2.2 * len(kinds), 0.45 * len(claims) + 1.6), squeeze=False,
                             sharey=True)
    seen = set()
    for ax, kind in zip(axes[0], kinds):
        for i, c in enumerate(claims):
            for v in c["verdicts"]:
                if v["varies"] != kind:
                    continue
                color, marker, label = VERDICT_STYLE.get(v["verdict"], VERDICT_STYLE[None])
                ax.scatter([v["value"]], [i], color=color, marker=marker, s=60,
                           label=None if label in seen else label)
                seen.add(label)
        ax.set_xscale("log")
        values = sorted({v["value"] for v in claims[0]["verdicts"] if v["varies"] == kind})
        ax.set_xticks(values)
        ax.set_xticklabels([f"{x:g}" for x in values], fontsize=7)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        if kind == "spacing":
            ax.invert_xaxis()  # denser to the right
        ax.set_xlabel(title[kind], fontsize=8)
        ax.grid(alpha=0.3)
    axes[0][0].set_yticks(range(len(claims)))
    axes[0][0].set_yticklabels([c["id"] for c in claims], fontsize=7)
    axes[0][0].invert_yaxis()
    fig.legend(loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.suptitle("The thesis's claims against ray density and the ray models' parameters", fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    save(fig, out / "thesis_study.png", written)


def thesis_figures(thesis, out, written):
    rows = thesis["rows"]
    if not rows:
        return
    note = f"{thesis['sweep']}, {image_note(thesis)}, {len(thesis['cameras'])} cameras"
    volumes = sorted({r["volume"] for r in rows})
    filters = [f for f in ("nearest", "trilinear", "tricubic", "catmull-rom") if select(rows, filter=f)]
    ways = sorted({r["ways"] for r in rows})
    rays = [m for m in ("straight", "bent", "scatter", "refract") if select(rows, rays=m)]

    vol = "brain" if "brain" in volumes else volumes[0]
    fig, axes = plt.subplots(1, len(filters), figsize=(4 * len(filters), 3.6), squeeze=False)
    for ax, f in zip(axes[0], filters):
        thesis_panel(ax, select(rows, volume=vol, filter=f, rays=rays[0], ways=ways[0]), f"{vol}, {f}")
    axes[0][0].set_ylabel("misses per filter application")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Cache misses per filter application ({rays[0]} rays, {ways[0]}-way LRU; {note})", fontsize=9)
    fig.tight_layout()
    save(fig, out / "thesis_fig3_1.png", written)

    f = "trilinear" if "trilinear" in filters else filters[0]
    fig, axes = plt.subplots(len(volumes), len(ways), figsize=(3.6 * len(ways), 3 * len(volumes)), squeeze=False)
    for i, v in enumerate(volumes):
        for j, w in enumerate(ways):
            thesis_panel(axes[i][j], select(rows, volume=v, filter=f, rays=rays[0], ways=w), f"{v}, {w}-way")
        axes[i][0].set_ylabel("misses / filter app.")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Linear ray traversal, {f} ({note})", fontsize=9)
    fig.tight_layout()
    save(fig, out / "thesis_fig3_3.png", written)

    w = 4 if 4 in ways else ways[-1]
    fig, axes = plt.subplots(len(volumes), len(rays), figsize=(3.6 * len(rays), 3 * len(volumes)), squeeze=False)
    for i, v in enumerate(volumes):
        for j, m in enumerate(rays):
            thesis_panel(axes[i][j], select(rows, volume=v, filter=f, rays=m, ways=w), f"{v}, {m} rays")
        axes[i][0].set_ylabel("misses / filter app.")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Ray models, {f}, {w}-way LRU ({note})", fontsize=9)
    fig.tight_layout()
    save(fig, out / "thesis_fig3_4.png", written)


def runs_range(middles, runs):
    """Error bars (below, above) from each middle to the least and largest of its runs' values."""
    return [[m - min(v) for m, v in zip(middles, runs)], [max(v) - m for m, v in zip(middles, runs)]]


def speed_vs_error_figure(sve, out, written, suffix=""):
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    sim = sve["simulator"]["rows"]
    if sim:
        fractions = [r["fraction"] for r in sim]
        levels = sorted(sim[0]["relative_error"].keys())
        for level in levels:
            a.plot(fractions, [100 * r["relative_error"][level] for r in sim], marker="o", label=f"{level} error")
        a.set_xscale("log", base=2)
        a.set_xlabel("fraction of sets simulated")
        a.set_ylabel("miss estimate error (%)")
        a2 = a.twinx()
        speedups = [r["speedup"] for r in sim]
        a2.plot(fractions, speedups, color="gray", ls="--", marker="x", label="speed-up")
        if all(r.get("speedup_runs") for r in sim):  # pooled: the range of the runs' own speed-ups
            a2.errorbar(fractions, speedups, yerr=runs_range(speedups, [r["speedup_runs"] for r in sim]),
                        fmt="none", ecolor="gray", capsize=3)
        a2.set_ylabel("speed-up over the full simulation")
        a.legend(loc="upper left", fontsize=7)
        a2.legend(loc="upper right", fontsize=7)
        a.set_title(f"Set sampling ({sve['simulator']['scene']}, {sve['simulator']['filter']})", fontsize=9)
    ren = sve["renderer"]["rows"]
    by_filter = defaultdict(list)
    for r in ren:
        by_filter[r["filter"]].append(r)
    for f, rs in by_filter.items():
        rs.sort(key=lambda r: r["step"])
        ms = [1e3 * r["seconds"] for r in rs]
        line, = b.plot(ms, [r["rmse"] for r in rs], marker="o", label=f)
        if all(r.get("runs") for r in rs):  # pooled: the range of the runs' times
            b.errorbar(ms, [r["rmse"] for r in rs], xerr=runs_range(ms, [[1e3 * x for x in r["runs"]] for r in rs]),
                       fmt="none", ecolor=line.get_color(), capsize=3)
        for r in rs:
            b.annotate(f"{r['step']:g}", (1e3 * r["seconds"], r["rmse"]), fontsize=6, xytext=(3, 3),
                       textcoords="offset points")
    b.set_xscale("log")
    b.set_xlabel("render time (ms, one view)")
    b.set_ylabel("RMSE against tricubic, step 0.25")
    b.set_title("Renderer: step (labels, voxels) and filter", fontsize=9)
    b.legend(fontsize=7)
    b.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, out / f"speed_vs_error{suffix}.png", written)


# What each panel holds: the measured event, the simulated level it is held against, and labels.
MEASURED_PANELS = [
    ("l1d_demand_misses", "L1", "measured L1 demand misses", "L1 demand misses"),
    ("l1d_fills", "L1", "measured L1 fills (demand and prefetch)", "L1 fills"),
    ("l2_demand_misses", "L2", "measured L2 demand misses", "L2 demand misses"),
]


def simulated_vs_measured_figure(results, out, written, suffix=""):
    panels = []
    for event, level, ylabel, title in MEASURED_PANELS:
        pts = []
        for r in results:
            m = r.get("measured") or {}
            lru = (r.get("simulated") or {}).get("lru") or {}
            if event in m and level in lru and lru[level].get("misses"):
                v = m[event]["value"]
                pts.append((lru[level]["misses"], v, r["layout"], m[event].get("min", v), m[event].get("max", v)))
        if pts:
            panels.append((level, ylabel, title, pts))
    fig, axes = plt.subplots(1, max(1, len(panels)), figsize=(4.2 * max(1, len(panels)), 4), squeeze=False)
    for ax, (level, ylabel, title, pts) in zip(axes[0], panels):
        for layout in sorted({p[2] for p in pts}):
            color, marker = LAYOUT_STYLE.get(layout, ("black", "x"))
            sel = [p for p in pts if p[2] == layout]
            median = statistics.median(p[1] / p[0] for p in sel)
            ax.scatter([p[0] for p in sel], [p[1] for p in sel], color=color, marker=marker, s=14,
                       label="%s (median %.2fx)" % (layout, median))
            # Each count's range over its repetitions (in a pooled report: over every run's).
            spread = [p for p in sel if p[4] > p[3]]
            if spread:
                ax.errorbar([p[0] for p in spread], [p[1] for p in spread],
                            yerr=[[p[1] - p[3] for p in spread], [p[4] - p[1] for p in spread]],
                            fmt="none", ecolor=color, elinewidth=0.6, alpha=0.6)
        lo = min(x for p in pts for x in (p[0], p[1], p[3]) if x > 0)
        hi = max(max(p[0], p[1], p[4]) for p in pts)
        ax.plot([lo, hi], [lo, hi], color="gray", lw=0.8, ls="--", label="equal")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("simulated %s misses (lru)" % level)
        ax.set_ylabel(ylabel)
        ax.set_title(title + " against the simulator's\n(bars: each count's min..max over its repetitions)",
                     fontsize=8)
        ax.legend(fontsize=6)
    if not panels:
        ax = axes[0][0]
        reason = next((r.get("measured_reason") for r in results if r.get("measured_reason")), "no measurements")
        ax.axis("off")
        ax.text(0.5, 0.5, "No hardware counts in this report:\n" + wrap(reason, 60), ha="center", va="center",
                fontsize=8, transform=ax.transAxes)
        ax.set_title("Simulated against measured misses", fontsize=9)
    fig.tight_layout()
    save(fig, out / f"simulated_vs_measured{suffix}.png", written)


def ns_per_sample_figure(results, out, written, suffix=""):
    groups = defaultdict(lambda: defaultdict(list))
    for r in results:
        groups[(r["filter"], r["rays"])][r["layout"]].append(r["ns_per_sample"])
    if not groups:
        return
    keys = sorted(groups)
    layouts = [l for l in LAYOUT_STYLE if any(l in groups[k] for k in keys)]
    fig, ax = plt.subplots(figsize=(max(6, 1.4 * len(keys)), 3.8))
    width = 0.8 / max(1, len(layouts))
    for i, layout in enumerate(layouts):
        xs, ys = [], []
        for j, k in enumerate(keys):
            v = sorted(groups[k].get(layout, []))
            if v:
                xs.append(j + i * width)
                ys.append(v[len(v) // 2])
        ax.bar(xs, ys, width, color=LAYOUT_STYLE[layout][0], label=layout)
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(keys))])
    ax.set_xticklabels([f"{f}\n{r}" for f, r in keys], fontsize=7)
    ax.set_ylabel("ns per sample (median over scenes)")
    ax.legend(fontsize=7)
    ax.set_title("Native time per sample by layout", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    save(fig, out / f"ns_per_sample{suffix}.png", written)


def repetitions_figure(reports, out, written, suffix=""):
    scenes = defaultdict(list)  # scene -> [(layout, [time / its median])]
    passes = defaultdict(list)  # scene -> [factors of one round robin]
    orders = set()
    for rep in reports:
        suite = rep.get("context", {}).get("suite", {})
        orders.add(suite.get("repetition_order", "back_to_back"))
        # A pooled report's passes: each run's after the run before it, as its times are.
        start = defaultdict(int)  # (scene, run) -> the first repetition of that run
        width = defaultdict(int)  # (scene, run) -> its repetitions
        for p in suite.get("passes", []):
            width[(p["scene"], p.get("run", 0))] = max(width[(p["scene"], p.get("run", 0))], len(p["factors"]))
        for (scene, run) in sorted(width):
            start[(scene, run)] = sum(w for (sc, r), w in width.items() if sc == scene and r < run)
        for p in suite.get("passes", []):
            passes[p["scene"]].append((start[(p["scene"], p.get("run", 0))], p["factors"]))
        pooled = rep.get("context", {}).get("pooled")
        if pooled:
            orders.add(f"{pooled['runs']} runs pooled")
        for r in rep.get("results", []):
            seconds = r["time"].get("seconds", [])
            m = sorted(seconds)[len(seconds) // 2] if seconds else 0
            if len(seconds) > 1 and m > 0:
                scenes[r["scene"]].append((r["layout"], [x / m for x in seconds]))
    if not scenes:
        return
    names = sorted(scenes)
    fig, axes = plt.subplots(1, len(names), figsize=(max(4.8, 3.6 * len(names)), 3.4), squeeze=False, sharey=True)
    for ax, scene in zip(axes[0], names):
        for layout, ratios in scenes[scene]:
            ax.plot(range(1, len(ratios) + 1), ratios, color=LAYOUT_STYLE.get(layout, ("gray", ""))[0],
                    alpha=0.35, lw=0.8)
        for i, (first, factors) in enumerate(passes.get(scene, [])):
            xs = [first + k + 1 for k, f in enumerate(factors) if f is not None]
            ax.plot(xs, [f for f in factors if f is not None], color="black", lw=2, marker="o",
                    label="pass factor" if i == 0 else None)
        ax.axhline(1.0, color="gray", lw=0.5)
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
        ax.set_xlabel("repetition (round robin: pass)", fontsize=8)
        ax.set_title(scene if len(scene) < 30 else "..." + scene[-27:], fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("time / the experiment's median")
    for layout, (color, _) in LAYOUT_STYLE.items():
        axes[0][-1].plot([], [], color=color, label=layout)
    axes[0][-1].legend(fontsize=7)
    fig.suptitle(f"Repetitions in the order taken ({', '.join(sorted(orders))})", fontsize=9)
    fig.tight_layout()
    save(fig, out / f"repetitions{suffix}.png", written)


def cost_model_figure(cost, out, written, suffix=""):
    calibrated = cost.get("calibrated") if isinstance(cost, dict) else None
    if not isinstance(calibrated, dict) or not calibrated.get("fits"):
        return
    fits = calibrated["fits"]
    overlapped = calibrated.get("overlapped")
    floor_fits = {f["filter"]: f["layouts"] for f in overlapped.get("fits", [])} \
        if isinstance(overlapped, dict) else {}
    bounded = calibrated.get("bounded")
    bounded_fits = {f["filter"]: f["layouts"] for f in bounded.get("fits", []) if "layouts" in f} \
        if isinstance(bounded, dict) else {}
    fig, axes = plt.subplots(1, len(fits), figsize=(4.2 * len(fits), 3.8), squeeze=False)
    for ax, f in zip(axes[0], fits):
        layouts = [l for l in LAYOUT_STYLE if l in f["layouts"]]
        xs = range(len(layouts))
        addressing = [max(0.0, f["layouts"][l]["addressing_share"]) for l in layouts]
        memory = [f["layouts"][l]["memory_share"] for l in layouts]
        ax.bar(xs, addressing, 0.6, color="tab:gray", label="addressing, arithmetic")
        ax.bar(xs, memory, 0.6, bottom=addressing, color="tab:orange", label="memory (at most)")
        # The other side of the bracket: the share with every miss at the overlapped chases' floor,
        # drawn darker from the bottom of the memory bar.
        floor = floor_fits.get(f["filter"], {})
        lower = [min(memory[x], floor[l]["memory_share"]) if l in floor else None
                 for x, l in enumerate(layouts)]
        if any(v is not None for v in lower):
            ax.bar([x for x in xs if lower[x] is not None], [v for v in lower if v is not None], 0.6,
                   bottom=[addressing[x] for x in xs if lower[x] is not None], color="tab:red",
                   label="memory (at least, but for prefetching)")
        # Between the two: the share with each level's cost fitted within the bracket, a black tick
        # from the same base.
        fitted = bounded_fits.get(f["filter"], {})
        ticks = [(x, fitted[l]["memory_share"]) for x, l in enumerate(layouts) if l in fitted]
        if ticks:
            ax.hlines([addressing[x] + v for x, v in ticks], [x - 0.3 for x, _ in ticks],
                      [x + 0.3 for x, _ in ticks], colors="black", linewidth=1.5,
                      label="memory (costs fitted within the bracket)")
        # Each label above its bar, held inside the axes: a fit whose memory share passes 1 (a negative
        # addressing cost) would put it far above them, where tight_layout finds no room for it.
        for x, l in zip(xs, layouts):
            ax.text(x, min(addressing[x] + memory[x], 1.1) + 0.02,
                    f"{f['layouts'][l]['ns_per_sample']:.0f} ns", ha="center", fontsize=7)
        ax.set_xticks(list(xs))
        ax.set_xticklabels(layouts, fontsize=8)
        ax.set_ylim(0, 1.15)
        ax.set_ylabel("share of time")
        ax.set_title(f"{f['filter']}: {f['observations']} results, R$^2$ {f['r2']:.2f}", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="lower left")
    costs = ", ".join(f"{k} miss {v:.1f} ns" for k, v in calibrated["ns_per_miss"].items())
    if floor_fits:
        costs += "; at the overlapped floor " + ", ".join(
            f"{k} {v:.2f} ns" for k, v in overlapped["ns_per_miss"].items())
    fig.suptitle(wrap(f"Calibrated cost model ({costs}, from pointer chases; labels: ns per sample "
                      "besides the misses at the dependent latencies)", 90), fontsize=8)
    fig.tight_layout()
    save(fig, out / f"cost_model{suffix}.png", written)


def experiment_key(r):
    """What matches an experiment across reports, as raycurve compare matches them."""
    return (r.get("scene"), r.get("layout"), r.get("voxel"), r.get("filter"), r.get("gradient"), r.get("rays"),
            tuple(r.get("image") or ()), r.get("step"), tuple(r.get("cameras") or ()))


def relative_spread(middle, lo, hi):
    return (hi - lo) / middle if middle > 0 else 0.0


def fit_ratios(fits_a, fits_b, can_judge):
    """Each filter and layout's ns per sample of two cost models' fits, B over A, with the ratio's noise:
    two standard errors of the difference over A where both give them and can_judge, else infinite (shown,
    never judged)."""
    pts = []
    by_filter = {f.get("filter"): f for f in fits_b or [] if isinstance(f, dict)}
    for fa in fits_a or []:
        fb = by_filter.get(fa.get("filter")) if isinstance(fa, dict) else None
        if not fb or not isinstance(fa.get("layouts"), dict) or not isinstance(fb.get("layouts"), dict):
            continue
        for layout, la in fa["layouts"].items():
            lb = fb["layouts"].get(layout)
            if not isinstance(la, dict) or not isinstance(lb, dict):
                continue
            a, b = la.get("ns_per_sample"), lb.get("ns_per_sample")
            if not (isinstance(a, (int, float)) and isinstance(b, (int, float)) and a > 0 and b > 0):
                continue
            se_a, se_b = la.get("ns_per_sample_se"), lb.get("ns_per_sample_se")
            judged = can_judge and isinstance(se_a, (int, float)) and isinstance(se_b, (int, float))
            noise = 2 * (se_a ** 2 + se_b ** 2) ** 0.5 / a if judged else float("inf")
            pts.append(((fa["filter"], layout), b / a, noise))
    return pts


def compare_figure(named, out, written, threshold=0.05):
    """Each report after the first against the first, experiment by experiment: the median time's ratio
    B/A and, where both measured them, the L1 demand misses', judged as raycurve compare judges them
    (beyond the larger spread of the two and the threshold: filled)."""
    base_label, base = named[0]
    first = {experiment_key(r): r for r in base["results"]}
    rows = []
    for label, rep in named[1:]:
        panels = {"time": [], "measured L1 demand misses": []}
        for r in rep["results"]:
            a = first.get(experiment_key(r))
            if a is None:
                continue
            group = (r["scene"], r["layout"])
            ta, tb = a["time"], r["time"]
            if ta["median_s"] > 0 and tb["median_s"] > 0:  # a ratio on a log axis
                noise = max(relative_spread(ta["median_s"], ta.get("min_s", ta["median_s"]), ta.get("max_s", ta["median_s"])),
                            relative_spread(tb["median_s"], tb.get("min_s", tb["median_s"]), tb.get("max_s", tb["median_s"])))
                panels["time"].append((group, tb["median_s"] / ta["median_s"], noise))
            ma = (a.get("measured") or {}).get("l1d_demand_misses")
            mb = (r.get("measured") or {}).get("l1d_demand_misses")
            if ma and mb and ma["value"] > 0 and mb["value"] > 0:
                noise = max(relative_spread(ma["value"], ma.get("min", ma["value"]), ma.get("max", ma["value"])),
                            relative_spread(mb["value"], mb.get("min", mb["value"]), mb.get("max", mb["value"])))
                panels["measured L1 demand misses"].append((group, mb["value"] / ma["value"], noise))
        # The free fit's cost of a sample per filter and layout, judged as raycurve compare judges it:
        # beyond two standard errors of the difference and the threshold (a ratio's "noise" of
        # 2 sqrt(se_a^2 + se_b^2) / a); not judged where one fit measured misses and the other simulated.
        # The calibrated fit's beside it, shown and never judged, as raycurve compare shows it: its
        # misses are priced at the chased latencies, and a layout's cost is what remains of its time,
        # with no standard error.
        ca, cb = base.get("cost_model"), rep.get("cost_model")
        if isinstance(ca, dict) and isinstance(cb, dict):
            cal_a, cal_b = ca.get("calibrated"), cb.get("calibrated")
            for key, fits_a, fits_b, can_judge in (
                    ("free fit's ns per sample", ca.get("fits"), cb.get("fits"), ca.get("misses") == cb.get("misses")),
                    ("calibrated fit's ns per sample", cal_a.get("fits") if isinstance(cal_a, dict) else None,
                     cal_b.get("fits") if isinstance(cal_b, dict) else None, False)):
                panels[key] = fit_ratios(fits_a, fits_b, can_judge)
        rows.append((label, [(k, v) for k, v in panels.items() if v]))
    if not any(p for _, p in rows):
        return
    width = max(len(p) for _, p in rows)
    fig, axes = plt.subplots(len(rows), width, figsize=(6.5 * width, 3.6 * len(rows)), squeeze=False)
    for (label, panels), line in zip(rows, axes):
        for ax in line[len(panels):]:
            ax.axis("off")
        for ax, (what, pts) in zip(line, panels):
            groups = sorted({g for g, _, _ in pts}, key=lambda g: (g[0], list(LAYOUT_STYLE).index(g[1])
                                                                  if g[1] in LAYOUT_STYLE else 9))
            where = {g: i for i, g in enumerate(groups)}
            seen = set()
            for layout in [l for l in LAYOUT_STYLE if any(g[1] == l for g in groups)]:
                color, marker = LAYOUT_STYLE[layout]
                sel = [(g, ratio, noise) for g, ratio, noise in pts if g[1] == layout]
                # Spread within a group so that the experiments of one scene and layout do not overlap.
                count, total = defaultdict(int), defaultdict(int)
                for g, _, _ in sel:
                    total[g] += 1
                xs = []
                for g, _, _ in sel:  # centred on the group's tick
                    xs.append(where[g] + 0.06 * (count[g] - (total[g] - 1) / 2))
                    count[g] += 1
                moved = [abs(ratio - 1) > max(noise, threshold) for _, ratio, noise in sel]
                med = statistics.median(ratio for _, ratio, _ in sel)
                for beyond in (True, False):
                    idx = [i for i, m in enumerate(moved) if m == beyond]
                    if not idx:
                        continue
                    ax.scatter([xs[i] for i in idx], [sel[i][1] for i in idx], s=16, marker=marker,
                               color=color if beyond else "none", edgecolors=color,
                               label=f"{layout} (median {med:.2f}x)" if layout not in seen else None)
                    seen.add(layout)
            ax.axhline(1.0, color="gray", lw=0.8)
            for bound in (1 - threshold, 1 + threshold):
                ax.axhline(bound, color="gray", lw=0.5, ls="--")
            ax.set_yscale("log")
            # Ratios people read at a glance, those within the axis's range, and no minor labels.
            lo, hi = ax.get_ylim()
            ticks = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2, 3, 5, 10) if hi / lo > 3 else \
                (0.5, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2)
            ax.set_yticks([t for t in ticks if lo <= t <= hi])
            ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.set_xticks(range(len(groups)))
            ax.set_xticklabels([f"{first}\n{layout}" for first, layout in groups], fontsize=6)
            ax.set_ylabel(f"B/A, {what}", fontsize=8)
            if what == "free fit's ns per sample":
                title = (f"B {label} over A {base_label}: the cost model's {what}, by filter and layout "
                         f"(filled: beyond two standard errors of the difference and {100 * threshold:g}%)")
            elif what == "calibrated fit's ns per sample":
                title = (f"B {label} over A {base_label}: the cost model's {what}, by filter and layout "
                         f"(misses at each run's chased latencies, the rest of the time the layout's: no "
                         f"standard errors, so shown, never filled)")
            else:
                title = (f"B {label} over A {base_label}: {what}, {len(pts)} experiments (filled: beyond "
                         f"the larger spread of the two and {100 * threshold:g}%)")
            ax.set_title(wrap(title, 80), fontsize=8)
            ax.grid(axis="y", alpha=0.3)
            ax.legend(fontsize=6)
    fig.tight_layout()
    save(fig, out / "compare.png", written)


def wrap(text, width):
    # A word longer than a line (a full event string) is cut into pieces of the line's width.
    words, lines, line = [], [], ""
    for w in text.split():
        words += [w[i:i + width] for i in range(0, len(w), width)]
    for w in words:
        if len(line) + len(w) + 1 > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    lines.append(line)
    return "\n".join(lines)


def save(fig, path, written):
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    written.append(path)


def parse_args(args):
    """(out folder or None, report names), or an exit status after printing why."""
    out, names, i = None, [], 0
    while i < len(args):
        a = args[i]
        if a in ("-h", "--help"):
            print(__doc__.strip())
            return 0
        if a == "--out" or a.startswith("--out="):
            value = a[len("--out="):] if a.startswith("--out=") else (args[i + 1] if i + 1 < len(args) else "")
            if not value:
                print("plot.py: --out needs a folder", file=sys.stderr)
                return 2
            out = pathlib.Path(value)
            i += 1 if a.startswith("--out=") else 2
            continue
        if a == "--":
            names += args[i + 1:]
            break
        if a.startswith("-") and a != "-":
            print(f"plot.py: unknown option '{a}' (see --help)", file=sys.stderr)
            return 2
        names.append(a)
        i += 1
    if not names:
        print("plot.py: no report given (usage: reports/plot.py [--out DIR] REPORT.json ...)", file=sys.stderr)
        return 2
    return out, names


def main(argv):
    parsed = parse_args(argv[1:])
    if isinstance(parsed, int):
        return parsed
    out, args = parsed
    try:
        sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
        import validate

        checker = validate.validator()
    except ImportError:  # without python3-jsonschema: the schema string only
        validate = checker = None
    reports = []
    for name in args:
        try:
            reports.append(json.loads(pathlib.Path(name).read_text()))
        except (OSError, ValueError) as e:
            print(f"plot.py: {name}: cannot read the report: {e}", file=sys.stderr)
            return 1
        if not isinstance(reports[-1], dict) or reports[-1].get("schema") != "raycurve-report/1":
            print(f"plot.py: {name}: not a raycurve-report/1 report", file=sys.stderr)
            return 1
        problem = validate.violations(checker, reports[-1]) if checker else None
        if problem:
            print(f"plot.py: {name}: not a valid report: {problem}", file=sys.stderr)
            return 1
    if out is None:
        out = pathlib.Path("reports/figures") / pathlib.Path(args[0]).stem
    out.mkdir(parents=True, exist_ok=True)
    written = []
    # Several runs (reports with results) each get their own figures, named after the report, and a
    # comparison with the first; one run's figures keep their plain names.
    runs = [(name, rep) for name, rep in zip(args, reports) if rep.get("results")]
    labels = {}
    for i, (name, _) in enumerate(runs):
        stem = "".join(c if c.isalnum() or c in "._-" else "_" for c in pathlib.Path(name).stem)
        labels[id(runs[i][1])] = stem if sum(pathlib.Path(n).stem == pathlib.Path(name).stem for n, _ in runs) == 1 \
            else f"{i + 1}-{stem}"
    several = len(runs) > 1
    try:
        for rep in reports:
            suffix = f"-{labels[id(rep)]}" if several and id(rep) in labels else ""
            if isinstance(rep.get("thesis"), dict):
                thesis_figures(rep["thesis"], out, written)
                if isinstance(rep["thesis"].get("study"), dict):
                    thesis_study_figure(rep["thesis"]["study"], out, written)
            if isinstance(rep.get("speed_vs_error"), dict):
                speed_vs_error_figure(rep["speed_vs_error"], out, written, suffix)
            if isinstance(rep.get("cost_model"), dict):
                cost_model_figure(rep["cost_model"], out, written, suffix)
            if rep.get("results"):
                simulated_vs_measured_figure(rep["results"], out, written, suffix)
                ns_per_sample_figure(rep["results"], out, written, suffix)
                repetitions_figure([rep], out, written, suffix)
        if several:
            compare_figure([(labels[id(rep)], rep) for _, rep in runs], out, written)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as e:
        if checker:  # the reports are valid: this is a defect of plot.py, to be seen whole
            raise
        # The schema could not be checked: a report missing what the figures read.
        print(f"plot.py: the reports lack what the figures need ({type(e).__name__}: {e})", file=sys.stderr)
        return 1
    for p in written:
        print(p)
    if not written:
        print("plot.py: nothing to plot in these reports", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except BrokenPipeError:  # the reader of the file list went away (| head): the figures are written
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(1)
