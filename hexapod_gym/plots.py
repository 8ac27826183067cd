"""Figures of an optimisation run (titled, labelled, with units; matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .morphology import PAPER_FINAL_COLUMN, PARAMETERS, TABLE7_COLUMNS, Morphology, paper_optimum

__all__ = ["plot_convergence", "plot_objectives_before_after", "plot_parameters", "parameters_figure",
           "plot_before_after_images"]

_UNITS = {"energy": "J/m", "rotation": "deg", "torque": "N·m", "translation": "m", "vibration": "m/s²",
          "mass": "kg", "dexterity": "-", "cost_of_transport": "-"}
_TITLES = {"energy": "Energy consumption f_E", "rotation": "Rotational motion f_r", "torque": "Torque differences f_τ",
           "translation": "Translational motion f_t", "vibration": "Vibration f_v", "dexterity": "Dexterity f_d"}


def pyplot():
    """``matplotlib.pyplot`` on the file-only Agg backend (no display needed), imported when a figure is first
    made: matplotlib is a dependency of the figures, not of the simulation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_convergence(history, path, *, initial_fitness: float | None = None, title: str = "Convergence") -> Path:
    """Fitness of every evaluation and the best so far, against the evaluation count."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    f = history["fitness"].to_numpy(dtype=float)
    n = np.arange(1, len(f) + 1)
    shown = np.minimum(f, np.nanpercentile(f, 95) if len(f) > 20 else f.max())
    ax.scatter(n, shown, s=6, alpha=0.35, color="tab:gray", label="evaluation (clipped at the 95th percentile)")
    ax.plot(n, np.minimum.accumulate(f), color="tab:blue", lw=2, label="best so far")
    if initial_fitness is not None:
        # the search starts from the initial structure projected into the search box (it lies outside for three
        # parameters), so the first evaluation is not this value: the label says which one the line is
        ax.axhline(initial_fitness, color="tab:red", ls="--", lw=1,
                   label=f"initial structure ({initial_fitness:g}; the search starts from it clipped into the box)")
    if "phase" in history.columns:
        for ph, grp in history.groupby("phase", sort=False):
            ax.axvline(grp.index.min() + 1, color="k", lw=0.5, alpha=0.4)
            ax.text(grp.index.min() + 1, ax.get_ylim()[1], f" {ph}", va="top", fontsize=8)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("multi-scenario fitness (Eq. 13) [-]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def plot_objectives_before_after(before, after, path, objectives=("energy", "rotation", "torque"),
                                 title: str = "Objectives before and after optimisation") -> Path:
    """Bars per scenario of each objective, initial vs optimised, and the change in % (like the paper's Fig. 8).

    ``before``/``after``: ``ScenarioSetResult.to_frame()`` tables (one row per scenario).
    """
    plt = pyplot()
    scen = list(before["scenario"])
    fig, axes = plt.subplots(1, len(objectives) + 1, figsize=(4.2 * (len(objectives) + 1), 4.2), dpi=110)
    x = np.arange(len(scen))
    changes = {}
    for ax, name in zip(axes, objectives):
        b = before[name].to_numpy(float)
        a = after.set_index("scenario").loc[scen, name].to_numpy(float)
        ax.bar(x - 0.2, b, 0.4, label="initial", color="tab:blue")
        ax.bar(x + 0.2, a, 0.4, label="optimised", color="tab:red")
        ax.set_xticks(x, scen, rotation=20)
        ax.set_ylabel(f"{name} [{_UNITS.get(name, '')}]")
        ax.set_title(_TITLES.get(name, name))
        ax.grid(axis="y", alpha=0.3)
        changes[name] = 100 * (a / b - 1)
    axes[0].legend(fontsize=8)
    ax = axes[-1]
    width = 0.8 / len(objectives)
    for i, name in enumerate(objectives):
        ax.bar(x + (i - (len(objectives) - 1) / 2) * width, changes[name], width, label=name)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(x, scen, rotation=20)
    ax.set_ylabel("change [%]")
    ax.set_title("Change in percentage")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def _paper_columns() -> dict[str, dict[str, float]]:
    return {c: paper_optimum(c).to_dict() for c in TABLE7_COLUMNS}


#: The widest span of ``plot_parameters``'s axis, in search-box widths; a value beyond it is drawn at the edge
#: as an arrow with its value written beside (e.g. ``--set body_height=5``, 98 box widths out).
PARAMETER_AXIS_LIMITS = (-3.0, 4.0)


def plot_parameters(best: dict[str, float], path, *, title: str = "Parameters against their search limits",
                    paper_column: str = PAPER_FINAL_COLUMN) -> Path:
    """Each parameter scaled to its search box [0, 1]: initial, ours and the paper's Table 7 result.

    The axis extends to every value shown (the initial structure lies outside the box for three parameters);
    a value beyond ``PARAMETER_AXIS_LIMITS`` is marked at the edge with an arrow and its value.  The title says
    how many initial values lie outside the box.
    """
    plt = pyplot()
    fig = parameters_figure(best, title=title, paper_column=paper_column)
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def parameters_figure(best: dict[str, float], *, title: str = "Parameters against their search limits",
                      paper_column: str = PAPER_FINAL_COLUMN):
    """The figure of :func:`plot_parameters` (a matplotlib ``Figure``, for inspection)."""
    plt = pyplot()
    paper = _paper_columns()[paper_column]
    names = [p.name for p in PARAMETERS]
    fig, ax = plt.subplots(figsize=(9, 7.5), dpi=110)
    y = np.arange(len(names))[::-1]

    def unit(p, v):
        return (v - p.lower) / (p.upper - p.lower)

    series = [("initial", "s", "tab:gray", {p.name: p.initial for p in PARAMETERS}, 3),
              (f"paper Table 7 ({paper_column})", "D", "tab:orange", paper, 3),
              ("this run", "o", "tab:blue", best, 4)]
    u_all = np.array([[unit(p, values[p.name]) for p in PARAMETERS] for *_, values, _ in series])
    cap_lo, cap_hi = PARAMETER_AXIS_LIMITS
    lo = max(cap_lo, min(-0.1, u_all.min() - 0.15))
    hi = min(cap_hi, max(1.1, u_all.max() + 0.15))
    ax.axvspan(0, 1, color="tab:green", alpha=0.08, label="search box")
    for (label, marker, color, values, z), u in zip(series, u_all):
        shown = np.clip(u, lo, hi)
        inside = shown == u
        ax.scatter(shown[inside], y[inside], marker=marker, color=color, label=label, zorder=z)
        for i in np.flatnonzero(~inside):  # beyond the widest axis: an arrow at the edge, and the value
            p = PARAMETERS[i]
            right = u[i] > hi
            ax.scatter([shown[i]], [y[i]], marker=">" if right else "<", color=color, s=60, zorder=z)
            ax.annotate(f"{values[p.name]:g} {p.unit}", (shown[i], y[i]), xytext=(-6 if right else 6, 6),
                        textcoords="offset points", ha="right" if right else "left", fontsize=7, color=color)
    labels = [f"{p.name} [{p.unit}]\n{p.lower:g} … {p.upper:g}" for p in PARAMETERS]
    ax.set_yticks(y, labels, fontsize=7)
    ax.set_xlabel("position in the search box (0 = lower limit, 1 = upper limit) [-]")
    outside = Morphology().outside_search_limits()
    ax.set_title(f"{title}\n{len(outside)} initial values lie outside the search box: {', '.join(outside)}",
                 pad=28, fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    ax.set_xlim(lo - 0.05, hi + 0.05)
    ax.legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.02), ncol=4, frameon=False)
    fig.tight_layout()
    return fig


def plot_before_after_images(before_img, after_img, path, title: str = "Robot before and after optimisation") -> Path:
    """The rendered robot, initial and optimised, side by side (like the paper's Fig. 7)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), dpi=110)
    for ax, img, lab in zip(axes, (before_img, after_img), ("initial structure", "optimised structure")):
        ax.imshow(img)
        ax.set_title(lab)
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)
