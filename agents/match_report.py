"""The match report (``docs/results/match.md``): every method of a sweep (``agents.sweep``) per
condition, the first throw against throws 2-5, aggregated over training seeds with rliable.

Per run and condition, the score is the median landing error (mm) over its held-out matches'
first throws, and over their throws 2-5 (on the basket also the share scored). Over a trained
method's runs (one per training seed) the table gives rliable's interquartile mean (IQM) with a
95 % stratified-bootstrap confidence interval (Agarwal et al., "Deep RL at the Edge of the
Statistical Precipice", NeurIPS 2021); a baseline has no training seed, so its interval is a
bootstrap over its matches. The performance profile is the share of (run, condition) pairs
whose median error on throws 2-5 is at most tau.
"""

from __future__ import annotations

import json
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.conditions import MATCH_CONDITIONS
from agents.files import read_json
from agents.reporting import RESULTS_DIR, Provenance, markdown_table, write_atomically
from agents.sweep import EVAL_SETS, METHODS
from throw_env import validation
from throw_env.errors import ConfigError, settings_check

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: The sets of matches a report can be on: those with every condition.
REPORT_SETS = [name for name, s in EVAL_SETS.items() if s.complete]
#: Bootstrap resamples for every interval (rliable's default, as its README uses it).
REPS = 50_000
#: Bootstrap resamples for the performance profiles' bands (rliable's default there).
PROFILE_REPS = 2000


def load_runs(sweep_dir: Path, eval_set: str = "test") -> list[dict[str, Any]]:
    """Every finished run of a sweep: its ``done.json`` with ``evaluation`` (its throws in the
    set of matches ``eval_set``, :data:`agents.sweep.EVAL_SETS`) and ``evaluations`` (``{set:
    throws}`` for every set the run has in full) added.

    Returns:
        One dict per run folder with a ``done.json``, in the folders' order.

    Raises:
        ConfigError: for an unknown set, a sweep without a finished run, a run without its
            evaluation of ``eval_set`` or lacking a condition in it, or a file that is not
            valid JSON (each named).
    """
    with settings_check():
        validation.choice("eval_set", eval_set, REPORT_SETS)
    runs = []
    for done in sorted(Path(sweep_dir, "runs").glob("*/done.json")):
        record = read_json(done, "finished run's record")
        record["evaluations"] = {}
        for name, kept in EVAL_SETS.items():
            path = done.parent / kept.file
            evaluation = read_json(path, "evaluation") if path.is_file() else None
            missing = [c for c in kept.condition_names if c not in (evaluation or {})]
            if name == eval_set and evaluation is None:
                raise ConfigError(
                    f"{done.parent} has done.json but no {kept.file} (the {name} matches): run "
                    "the sweep's command again to evaluate it (its training is kept), or move "
                    "the folder away"
                )
            if name == eval_set and missing:
                raise ConfigError(
                    f"{path} lacks the conditions {missing}: run the sweep's command again "
                    "to evaluate them (the rest is kept)"
                )
            if evaluation is not None and not missing:
                record["evaluations"][name] = evaluation
        record["evaluation"] = record["evaluations"][eval_set]
        record["folder"] = done.parent.name
        runs.append(record)
    if not runs:
        raise ConfigError(f"{sweep_dir} holds no finished run (runs/*/done.json)")
    return runs


def run_scores(
    run: dict[str, Any], condition: str, eval_set: str | None = None
) -> dict[str, float]:
    """One run's scores in one condition: median error (mm) of first throws and of throws
    2-5, and the share scored of each (basket); in the report's set of matches, or in
    ``eval_set``."""
    cell = _cells(run, eval_set)[condition]
    error = np.asarray(cell["error"], dtype=float) * 1000.0  # inf: a throw that never landed
    if error.ndim != 2 or error.shape[1] < 2:
        raise ValueError(
            f"run {run['folder']}: matches of {error.shape[-1] if error.ndim == 2 else 0} "
            "throws; the report compares the first throw with the later ones (throws >= 2)"
        )
    out = {"first": float(np.median(error[:, 0])), "later": float(np.median(error[:, 1:]))}
    if "scored" in cell:
        scored = np.asarray(cell["scored"], dtype=float)
        out["scored_first"] = float(scored[:, 0].mean())
        out["scored_later"] = float(scored[:, 1:].mean())
    return out


def _cells(run: dict[str, Any], eval_set: str | None) -> dict[str, Any]:
    """A run's throws per condition in the report's set of matches, or in ``eval_set``."""
    return run["evaluation"] if eval_set is None else run["evaluations"][eval_set]


def _iqm_intervals(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """rliable's IQM of one method's ``(runs, conditions)`` matrix, per condition (a column's
    IQM over its runs) and over all of them (the last entry), with 95 % stratified-bootstrap
    intervals over the runs: one bootstrap of the whole matrix, as rliable's README does it.

    Returns:
        ``(point, low, high)``, each of shape ``(conditions + 1,)``.

    rliable's bootstrap draws from NumPy's global generator (``np.random.choice``); it is not
    seeded here, so an interval's ends move by the Monte Carlo error of :data:`REPS` resamples
    between builds of the report (the points do not).
    """
    from rliable import library as rly

    def iqms(x: np.ndarray) -> np.ndarray:
        return np.append(iqm(x, axis=0), iqm(x.ravel(), axis=0))

    point, interval = rly.get_interval_estimates({"m": values}, iqms, reps=REPS)
    return point["m"], interval["m"][0], interval["m"][1]


def iqm(x: np.ndarray, axis: int) -> np.ndarray:
    """The interquartile mean along ``axis``: rliable's ``metrics.aggregate_iqm``
    (``scipy.stats.trim_mean(x, 0.25)``: the mean of the sorted values from index
    ``int(n / 4)`` to ``n - int(n / 4)``), vectorised over the other axes; rliable's own goes
    through SciPy's NaN-policy wrapper, 400 us a call, which the bootstrap's 50,000 resamples
    make minutes (a test holds the two equal)."""
    n = x.shape[axis]
    cut = int(0.25 * n)
    return np.mean(np.take(np.sort(x, axis=axis), range(cut, n - cut), axis=axis), axis=axis)


def _match_interval(
    run: dict[str, Any], condition: str, key: str, seed: int, eval_set: str | None = None
) -> tuple[float, float, float]:
    """A baseline's score with a 95 % bootstrap interval over its matches (in the report's set
    of matches, or in ``eval_set``)."""
    cell = _cells(run, eval_set)[condition]
    if key.startswith("scored"):
        data = np.asarray(cell["scored"], dtype=float)
    else:
        data = np.asarray(cell["error"], dtype=float) * 1000.0
    data = data[:, :1] if key.endswith("first") else data[:, 1:]
    rng = np.random.default_rng(seed)
    n = len(data)
    resampled = data[rng.integers(0, n, (REPS, n))]  # (REPS, matches, throws)
    if key.startswith("scored"):
        point, boots = float(np.mean(data)), resampled.mean(axis=(1, 2))
    else:
        point, boots = float(np.median(data)), np.median(resampled, axis=(1, 2))
    # order statistics, not interpolation: an infinite error (no landing) stays infinite
    low, high = np.percentile(boots, [2.5, 97.5], method="nearest")
    return point, float(low), float(high)


def _cell(value: tuple[float, float, float], percent: bool = False) -> str:
    point, low, high = value
    if percent:
        return f"{point:.1%} [{low:.1%}, {high:.1%}]"
    return f"{point:.2f} [{low:.2f}, {high:.2f}]"


def aggregate(
    runs: Sequence[dict[str, Any]], eval_set: str | None = None
) -> dict[str, dict[str, dict[str, Any]]]:
    """``{task: {condition: {method: row}}}`` in the report's set of matches (or in
    ``eval_set``, its conditions only); a row holds ``n`` (training seeds, 1 for a
    baseline), ``trained``, and per score key ``(point, low, high)``; a trained method's row
    also holds ``seeds`` (the runs' seeds) and per key ``"{key}/per_seed"`` (each run's score,
    in the seeds' order). ``{task: {"all conditions": ...}}`` holds a trained method's IQM over
    every (seed, condition) pair.

    Raises:
        ConfigError: for an ``eval_set`` a run lacks (a basket run has no one-target set), naming
            the runs.
    """
    lacking = [
        r["folder"] for r in runs if eval_set is not None and eval_set not in r["evaluations"]
    ]
    if lacking:
        raise ConfigError(
            f"eval_set = {eval_set!r}: the runs {lacking} have no evaluation of it in full "
            "(give only runs that have it)"
        )
    by_method: dict[str, list[dict[str, Any]]] = {}
    for run in sorted(runs, key=lambda r: (list(METHODS).index(r["method"]), r["seed"])):
        by_method.setdefault(run["method"], []).append(run)
    conditions = list(MATCH_CONDITIONS if eval_set is None else EVAL_SETS[eval_set].condition_names)
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for method, members in by_method.items():
        task, trained = METHODS[method].task, METHODS[method].per_seed
        scores = [[run_scores(r, c, eval_set) for c in conditions] for r in members]
        rows: dict[str, dict[str, Any]] = {
            c: {"n": len(members), "trained": trained} for c in [*conditions, ALL]
        }
        if trained:
            for condition in conditions:
                rows[condition]["seeds"] = [int(r["seed"]) for r in members]
        for k, key in enumerate(scores[0][0]):
            if trained:
                values = np.array([[cell[key] for cell in run] for run in scores])
                point, low, high = _iqm_intervals(values)
                for j, condition in enumerate([*conditions, ALL]):
                    rows[condition][key] = (float(point[j]), float(low[j]), float(high[j]))
                    if condition != ALL:
                        rows[condition][f"{key}/per_seed"] = values[:, j].tolist()
            else:
                for condition in conditions:
                    rows[condition][key] = _match_interval(
                        members[0], condition, key, seed=k, eval_set=eval_set
                    )
        for condition, row in rows.items():
            if condition != ALL or trained:
                out.setdefault(task, {}).setdefault(condition, {})[method] = row
    return out


#: The pseudo-condition of a trained method's IQM over every (seed, condition) pair.
ALL = "all conditions"


def performance_profile(runs: Sequence[dict[str, Any]], task: str, path: Path) -> None:
    """rliable's performance profile of the methods of ``task``: the share of (run, condition)
    pairs with median error on throws 2-5 at most tau (mm), with 95 % bootstrap bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly
    from rliable import plot_utils

    scores: dict[str, np.ndarray] = {}
    for method in dict.fromkeys(r["method"] for r in runs):
        if METHODS[method].task != task:
            continue
        members = [r for r in runs if r["method"] == method]
        # rliable counts scores above tau: use the negative error, so "above -tau" is "error
        # at most tau"
        scores[METHODS[method].label] = np.array(
            [[-run_scores(r, c)["later"] for c in MATCH_CONDITIONS] for r in members]
        )
    taus = np.linspace(0.0, 20.0, 81)
    profiles, cis = rly.create_performance_profile(scores, -taus, reps=PROFILE_REPS)
    fig, ax = plt.subplots(figsize=(7, 4))
    plot_utils.plot_performance_profiles(
        profiles,
        taus,
        performance_profile_cis=cis,
        xlabel=r"median landing error on the later throws, $\tau$ (mm)",
        ylabel=r"share with error $\leq \tau$",
        ax=ax,
    )
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(f"Performance profile ({task}): every condition, every training seed")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def by_throw(
    runs: Sequence[dict[str, Any]], method: str, condition: str, eval_set: str | None = None
) -> np.ndarray:
    """A method's median landing error (mm) at each throw index of ``condition``'s matches
    (in the report's set, or in ``eval_set``), one row per run: ``(runs, throws)``."""
    rows = []
    for run in (r for r in runs if r["method"] == method):
        error = np.asarray(_cells(run, eval_set)[condition]["error"], dtype=float) * 1000.0
        rows.append(np.median(error, axis=0))
    return np.array(rows)


#: Characters per line of a method's label in a plot's legend.
LEGEND_WIDTH = 48


def throw_index_plot(
    runs: Sequence[dict[str, Any]], task: str, path: Path, eval_set: str | None = None
) -> None:
    """:func:`throw_index_figure`, written to ``path`` (PNG)."""
    fig = throw_index_figure(runs, task, eval_set)
    import matplotlib.pyplot as plt  # (after the figure chose its backend)

    fig.savefig(path, dpi=110)
    plt.close(fig)


def throw_index_figure(
    runs: Sequence[dict[str, Any]], task: str, eval_set: str | None = None
) -> Figure:
    """Adaptation, shown directly: each method's median error against the throw's index in
    every condition of the report's set (or of ``eval_set``; one panel each); a trained
    method's line is the IQM of its seeds' medians, the band their range. The legend lies
    clear of every panel: in a spare one, or right of them all."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import ticker

    methods = [m for m in dict.fromkeys(r["method"] for r in runs) if METHODS[m].task == task]
    conditions = list(MATCH_CONDITIONS if eval_set is None else EVAL_SETS[eval_set].condition_names)
    cols = min(4, len(conditions))
    # constrained layout sizes the panels around the titles, labels and an outside legend
    fig, axes = plt.subplots(
        -(-len(conditions) // cols),
        cols,
        figsize=(12, 5.5),
        squeeze=False,
        sharex=True,
        layout="constrained",
    )
    for ax, condition in zip(axes.flat, conditions, strict=False):
        for method in methods:
            medians = by_throw(runs, method, condition, eval_set)
            index = np.arange(1, medians.shape[1] + 1)
            trained = METHODS[method].per_seed
            line = iqm(medians, axis=0) if trained else medians[0]
            (drawn,) = ax.plot(index, line, marker="o", ms=3, label=METHODS[method].label)
            if trained:  # the seeds' range, in the line's colour
                low, high = medians.min(axis=0), medians.max(axis=0)
                ax.fill_between(index, low, high, color=drawn.get_color(), alpha=0.15)
        ax.set_title(condition, fontsize=8)
        ax.set_yscale("log")
        ax.yaxis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(ticker.NullFormatter())
        ax.set_xticks(index)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(conditions) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    labels = [textwrap.fill(label, LEGEND_WIDTH) for label in labels]
    fig.supxlabel("throw in the match", fontsize=8)
    fig.supylabel("median landing error (mm, log)", fontsize=8)
    matches = "" if eval_set is None else f", {EVAL_SETS[eval_set].about}"
    fig.suptitle(f"Error against the throw's index ({task}{matches})", fontsize=9)
    if len(conditions) < axes.size:  # a spare panel holds the legend, clear of every curve
        axes.flat[len(conditions)].legend(handles, labels, loc="center", fontsize=7)
    else:  # right of the panels, which the layout narrows to make room for it
        fig.legend(handles, labels, loc="outside right center", fontsize=7)
    return fig


def set_comparison(runs: Sequence[dict[str, Any]], task: str) -> tuple[list[str], list[list[str]]]:
    """The later throws' score of each method of ``task`` in every set of matches the runs all
    have (a trained method's IQM over its seeds, a baseline's value): ``(header, rows)``, one
    row per condition, or no rows when fewer than two sets are there."""
    sets = [name for name in REPORT_SETS if all(name in r["evaluations"] for r in runs)]
    methods = [m for m in dict.fromkeys(r["method"] for r in runs) if METHODS[m].task == task]
    key = "scored_later" if task == "basket" else "later"
    header = ["condition"] + [f"{METHODS[m].label}: {' / '.join(sets)}" for m in methods]
    if len(sets) < 2:
        return header, []
    rows = []
    for condition in MATCH_CONDITIONS:
        cells = [condition]
        for method in methods:
            members = [r for r in runs if r["method"] == method]
            values = []
            for name in sets:
                scores = np.array([run_scores(r, condition, name)[key] for r in members])
                values.append(float(iqm(scores, axis=0)) if METHODS[method].per_seed else scores[0])
            cells.append(" / ".join(f"{v:.1%}" if task == "basket" else f"{v:.2f}" for v in values))
        rows.append(cells)
    return header, rows


def long_match_table(
    runs: Sequence[dict[str, Any]], task: str, eval_set: str, split: int
) -> tuple[list[str], list[list[str]]]:
    """The matches of ``eval_set`` (longer than the report's ``split`` throws) in two parts:
    per condition and method of ``task``, the median error (mm) of throws 2 to ``split`` and of
    the throws after, and on the basket the share scored of each; a trained method's cell is
    the IQM of its seeds' values. Returns ``(header, rows)``."""
    methods = [m for m in dict.fromkeys(r["method"] for r in runs) if METHODS[m].task == task]
    header = ["condition"] + [METHODS[m].label for m in methods]
    rows = []
    for condition in EVAL_SETS[eval_set].condition_names:
        cells = [condition]
        for method in methods:
            parts = []  # per run: (error early, error late[, scored early, scored late])
            for run in (r for r in runs if r["method"] == method):
                cell = _cells(run, eval_set)[condition]
                error = np.asarray(cell["error"], dtype=float) * 1000.0
                values = [np.median(error[:, 1:split]), np.median(error[:, split:])]
                if "scored" in cell:
                    scored = np.asarray(cell["scored"], dtype=float)
                    values += [scored[:, 1:split].mean(), scored[:, split:].mean()]
                parts.append(values)
            v = iqm(np.array(parts), axis=0)
            text = f"{v[0]:.2f} / {v[1]:.2f} mm"
            cells.append(text + (f"; {v[2]:.1%} / {v[3]:.1%} scored" if len(v) > 2 else ""))
        rows.append(cells)
    return header, rows


def match_report(
    sweep_dir: Path, out_dir: Path | None = RESULTS_DIR, eval_set: str = "test"
) -> str:
    """Build the report on the set of matches ``eval_set`` (:data:`agents.sweep.EVAL_SETS`)
    from the saved runs of ``sweep_dir``; write ``match.md``, ``match.json`` and the plots
    into ``out_dir`` (if given).

    Raises:
        ConfigError: for an unknown set, or runs that lack it (:func:`load_runs`).
    """
    sweep_dir = Path(sweep_dir)
    runs = load_runs(sweep_dir, eval_set)
    table = aggregate(runs)
    manifest = read_json(sweep_dir / "sweep.json", "sweep manifest")
    commands = [i["command"] for i in manifest["invocations"]]
    cpus_per_run = int(manifest["invocations"][-1].get("cpus_per_run", 1))
    throws = max(len(r["evaluation"]["nominal"]["error"][0]) for r in runs)
    matches = max(len(r["evaluation"]["nominal"]["error"]) for r in runs)
    later = f"throws 2-{throws}"
    added = [a for r in runs for a in r.get("added", [])]  # conditions evaluated later
    commits = sorted({r["commit"] for r in runs} | {a["commit"] for a in added})
    train = sum(r["train_seconds"] for r in runs)
    total = sum(r["seconds"] for r in runs) + sum(a["seconds"] for a in added)
    lines = [
        "# Matches: learning from misses",
        "",
        Provenance.now().block(),
        "",
        f"The sweep `{sweep_dir.name}` was made by "
        + "; then ".join(f"`{c}`" for c in commands)
        + f" (resumed {len(commands) - 1} times) at commit(s) {', '.join(f'`{c}`' for c in commits)}.",
        f"{len(runs)} runs; run time summed over runs {total / 3600:.2f} h ({train / 3600:.2f} h "
        f"of it training). A run asks Ray for {cpus_per_run} CPU(s) (the last invocation), so a machine of C cores "
        f"runs C / {cpus_per_run} at a time: the sweep's wall time is about the sum divided by "
        "the runs at once over all machines (down to the longest run, "
        f"{max(r['seconds'] for r in runs) / 60:.0f} min).",
        "",
        f"This report is on the `{eval_set}` set of matches ({EVAL_SETS[eval_set].about}; "
        f"match k of a condition is seeded {EVAL_SETS[eval_set].seed:,} + k). Every run also "
        "plays the other sets of `agents.sweep.EVAL_SETS` (a basket run not the one-target "
        "ones): the sets with every condition are compared at the end, the others have "
        "their own sections. "
        "Each run is evaluated on the same held-out matches per condition: "
        f"{matches} matches of {throws} throws, one robot and one perturbation draw per match; "
        "match k of a condition is the same robot, the same targets and start poses and the "
        "same per-step noise for every method (paired). Cells: median landing error in mm "
        "(the basket: also the share scored). **Two kinds of interval, not comparable:** a "
        "trained method's cell is rliable's IQM over its training seeds with a 95 % "
        f"stratified-bootstrap interval **over seeds** ({REPS:,} resamples of one runs x "
        "conditions matrix per method), and its seeds' own values follow in the last column; "
        "a baseline trains nothing, so its cell is the value over the matches with a 95 % "
        "bootstrap interval **over matches**. The interval over seeds says how much another "
        "set of training seeds would move the number, the one over matches how much another "
        "set of matches would.",
        "",
        "Conditions: the presets, and held-out robots no training used (the learned methods "
        "train on a mixture of nominal, realistic and hard robots): every realistic range "
        "widened 1.5 and 2.5 times about its nominal value (the supply voltage stops at the "
        "servo's 10 V minimum; widened twice is the `hard` preset, a training condition), and "
        "the nominal robot with one large bias beyond every training range: "
        + "; ".join(
            f"`{name}` ({', '.join(f'{k} = {v}' for k, v in robots.overrides)})"
            for name, robots in MATCH_CONDITIONS.items()
            if robots.overrides
        )
        + ".",
        "",
    ]
    for task, conditions in table.items():
        basket = task == "basket"
        lines += [f"## Task: {'HuroCup basket' if basket else 'point target'}", ""]
        lines += condition_tables(conditions, basket, later)
        lines += [f"![error against the throw's index]({_index_name(task)})", ""]
        for name in _extra_sets(runs, task):
            lines += [
                f"![error against the throw's index, the {name} set: "
                f"{EVAL_SETS[name].about}]({_index_name(task, name)})",
                "",
            ]
        lines += [
            f"![performance profile]({_profile_name(task)})",
            "",
        ]
    # match.json: the report set's table, and each one-target set's rows as "{set}: {condition}"
    record = {task: dict(conditions) for task, conditions in table.items()}
    for task in table:
        mine = _of_task(runs, task)
        for name in _extra_sets(runs, task):
            if EVAL_SETS[name].throws is None:  # the report's length: its tables, with intervals
                rows_of_set = aggregate(mine, name)[task]
                record[task].update({f"{name}: {c}": rows for c, rows in rows_of_set.items()})
                lines += [
                    f"## The {name} matches ({task}: {EVAL_SETS[name].about})",
                    "",
                    f"Match k of a condition is seeded {EVAL_SETS[name].seed:,} + k; cells and "
                    "intervals as in the tables above.",
                    "",
                    *condition_tables(rows_of_set, task == "basket", later, f"{name}: "),
                ]
                continue
            n = len(_cells(mine[0], name)[EVAL_SETS[name].condition_names[0]]["error"][0])
            header, rows = long_match_table(runs, task, name, throws)
            lines += [
                f"## The {name} matches ({task}: {EVAL_SETS[name].about}): throws 2-{throws} / "
                f"throws {throws + 1}-{n}",
                "",
                "Median landing error (and on the basket the share scored) of the throws a "
                "training match has, then of the later ones; a trained method's cell is the "
                "IQM of its seeds' values (no intervals).",
                "",
                markdown_table(header, rows),
                "",
            ]
        header, rows = set_comparison(runs, task)
        if rows:
            what = "share scored" if task == "basket" else "median error (mm)"
            lines += [
                f"## The sets of matches compared ({task}: {what} on {later})",
                "",
                "The same runs on each set of matches (a trained method: the IQM over its "
                "seeds; no intervals). A difference between the sets is how much the "
                "evaluation's matches alone move a number: a margin smaller than it is not "
                "established.",
                "",
                markdown_table(header, rows),
                "",
            ]
    text = "\n".join(lines)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_atomically(out / "match.md", text)
        write_atomically(out / "match.json", json.dumps(record, indent=1))
        for task in table:
            performance_profile(runs, task, out / _profile_name(task))
            throw_index_plot(runs, task, out / _index_name(task))
            for name in _extra_sets(runs, task):
                throw_index_plot(runs, task, out / _index_name(task, name), name)
    return text


def condition_tables(
    conditions: dict[str, dict[str, Any]], basket: bool, later: str, prefix: str = ""
) -> list[str]:
    """The report's lines for one task's :func:`aggregate` ``{condition: {method: row}}``: per
    condition a heading (``prefix`` before its name) and a table of its methods' throw 1, later
    throws (``later``, such as ``"throws 2-5"``) and per-seed values."""
    lines: list[str] = []
    for condition, methods in conditions.items():
        header = ["method", "seeds", "throw 1 (mm)", f"{later} (mm)"]
        if basket:
            header += ["scored, throw 1", f"scored, {later}"]
        header += [f"per seed, {later}" + (" (scored)" if basket else " (mm)")]
        rows = []
        for method, row in methods.items():
            cells = [
                METHODS[method].label,
                str(row["n"]) if row["trained"] else "-",
                _cell(row["first"]),
                _cell(row["later"]),
            ]
            if basket:
                cells += [_cell(row["scored_first"], True), _cell(row["scored_later"], True)]
            per_key = "scored_later/per_seed" if basket else "later/per_seed"
            if per_key in row:
                form = "{:.0%}" if basket else "{:.2f}"
                per = ", ".join(
                    f"s{seed}: {form.format(v)}"
                    for seed, v in zip(row["seeds"], row[per_key], strict=True)
                )
            else:
                per = "-"
            rows.append([*cells, per])
        title = (
            f"### {prefix}{condition}"
            if condition != ALL
            else f"### {prefix}All conditions "
            "(a trained method's IQM over every seed and condition)"
        )
        lines += [title, "", markdown_table(header, rows), ""]
    return lines


def _of_task(runs: Sequence[dict[str, Any]], task: str) -> list[dict[str, Any]]:
    """The runs of ``task``'s methods."""
    return [r for r in runs if METHODS[r["method"]].task == task]


def _extra_sets(runs: Sequence[dict[str, Any]], task: str) -> list[str]:
    """The sets of matches with only some conditions (longer matches, or one target) that every
    run of ``task`` has."""
    mine = _of_task(runs, task)
    return [
        name
        for name, s in EVAL_SETS.items()
        if not s.complete and s.plays(task) and all(name in r["evaluations"] for r in mine)
    ]


def _index_name(task: str, eval_set: str | None = None) -> str:
    return (
        f"match_by_throw_{task}.png"
        if eval_set is None
        else f"match_by_throw_{eval_set}_{task}.png"
    )


def _profile_name(task: str) -> str:
    return f"match_profile_{task}.png"
