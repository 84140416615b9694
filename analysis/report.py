"""``stairbench analyze RUNS``: tables, figures, claims, generalisation and REPORT.md."""

from __future__ import annotations

import platform
from pathlib import Path

import pandas as pd

from stairbench.analysis.aggregates import write_aggregates
from stairbench.analysis.claims import (CHASSIS_I, CONVERGENCE_BAND, PAPER_CONVERGENCE, PAPER_STEPS_PER_EPISODE, REWARDS,
                             VERDICTS, convergence, evaluate_claims)
from stairbench.analysis.figures import claims_figure, configuration_overlay, write_figures
from stairbench.benchmark.stats import mean_ci, stratified_mean_ci
from stairbench.analysis.generalisation import generalisation, summarise
from stairbench.analysis.transfer import cell, write_transfer
from stairbench.analysis.tables import PAPER_TABLE_II, PAPER_TABLE_III, paper_table, write_tables
from stairbench.benchmark.conditions import PAPER_CONDITIONS, grid
from stairbench.benchmark.evaluation import load_evaluations
from stairbench.benchmark.store import scan_tree


PAPER_SEEDS = 3  # the paper's protocol: three training repetitions per condition


class IncompleteResults(ValueError):
    """A results tree that lacks, or holds damaged or failed, runs of its grid."""


def inventory(root: Path) -> tuple[dict[str, Path], list[dict], list[str]]:
    """Verified completed runs, their manifests, and one line per run that is missing, failed or damaged.

    The expected grid is the paper's six conditions for every engine found, each engine with as
    many seeds as its highest seed found (DART's baselines have 3 seeds, the others 10).
    """
    tree = scan_tree(root)
    tree.check(allow_incomplete=True)  # a run that is not its path's is refused, whatever is allowed
    runs, manifests = tree.runs, list(tree.manifests.values())
    problems = [f"damaged: {p}" for p in tree.damaged] + [f"failed: {p}" for p in tree.failed]
    flagged = {line.split(":", 1)[0] for line in tree.damaged} | {line.split(" (", 1)[0] for line in tree.failed}
    if not manifests:
        raise FileNotFoundError(f"no completed runs under {root}" + (": " + "; ".join(problems) if problems else ""))
    for backend in sorted({m["config"]["backend"] for m in manifests}):
        seeds = max(m["config"]["seed"] for m in manifests if m["config"]["backend"] == backend) + 1
        for spec in grid([backend], ["paper"], seeds, manifests[0]["config"]["steps"]):
            if spec.relpath not in runs and str(root / spec.relpath) not in flagged:
                problems.append(f"missing: {root / spec.relpath}")
    return runs, manifests, problems


def load_tree(root: Path, allow_incomplete: bool) -> tuple[dict[str, Path], list[dict], list[str], pd.DataFrame]:
    """A verified tree's runs, manifests, problems and tidy rows, in today's readings: a tree made
    before I moved to the centroid has I at the chassis origin only, so its ``instability`` rows
    are that reading (``instability_chassis``), and it has no centroid I."""
    runs, ms, problems = inventory(root)
    if problems and not allow_incomplete:
        raise IncompleteResults(f"{root} is incomplete or damaged ({len(problems)} runs); fix or rerun them, "
                                "or pass --allow-incomplete:\n  " + "\n  ".join(problems))
    df = pd.concat([pd.read_csv(d / "metrics.csv") for d in runs.values()], ignore_index=True)
    if not (df.metric == CHASSIS_I).any():
        df["metric"] = df.metric.replace({"instability": CHASSIS_I})
    return runs, ms, problems, df


def configuration_of(ms: list[dict]) -> str:
    """The PPO configuration a tree's manifests name (``config_name``), or ``unnamed``."""
    names = sorted({m.get("config_name") or "unnamed" for m in ms})
    return "+".join(names)


def parse_variant(text: str) -> tuple[str, Path]:
    """``NAME=DIR`` from the command line."""
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise ValueError(f"--variant takes NAME=DIR (for example ppo-sb3=results/variants/ppo-sb3), got {text!r}")
    return name, Path(path)


def convergence_table(frames: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per engine and configuration: convergence in episodes and in time steps, pooled over the
    three rewards (strata) and per reward, mean [95% interval] over runs, beside the paper's."""
    rows = []
    for name, df in frames.items():
        for backend in sorted(df.backend.unique()):
            sub = df[df.backend == backend]
            try:
                strata = {unit: [convergence(sub, r, "none", unit) for r in REWARDS] for unit in ("episodes", "steps")}
            except ValueError:
                continue
            row = {"backend": backend, "configuration": name, "runs per reward": len(strata["episodes"][0])}
            for unit, fmt in (("episodes", "{:.0f}"), ("steps", "{:.0f}")):
                m, lo, hi = stratified_mean_ci(strata[unit])
                row[f"{unit}, pooled"] = f"{fmt.format(m)} [{fmt.format(lo)}, {fmt.format(hi)}]"
                for r, v in zip(REWARDS, strata[unit]):
                    m, lo, hi = mean_ci(v)
                    row[f"{unit}, {r}"] = f"{fmt.format(m)} [{fmt.format(lo)}, {fmt.format(hi)}]"
            rows.append(row)
    return pd.DataFrame(rows)


def episode_counts(frames: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per engine and configuration: learning episodes per run and steps per learning episode."""
    rows = []
    for name, df in frames.items():
        learn = df[(df.phase == "learn") & (df.metric == "length")]
        for backend, g in learn.groupby("backend"):
            per_run = g.groupby(["reward", "noise", "seed"])
            episodes, length = per_run.episode.nunique().values, per_run.value.mean().values
            e, elo, ehi = mean_ci(episodes)
            s, slo, shi = mean_ci(length)
            rows.append({"backend": backend, "configuration": name, "runs": len(episodes),
                         "learning episodes per run": f"{e:.0f} [{elo:.0f}, {ehi:.0f}]",
                         "steps per learning episode": f"{s:.1f} [{slo:.1f}, {shi:.1f}]"})
    return pd.DataFrame(rows)


def verdict_grid(claims: pd.DataFrame) -> pd.DataFrame:
    """Each claim and reading (rows) against every engine and configuration (columns), and whether
    the verdict is the same in all of them."""
    keys = ["claim", "text", "reading"]
    shown = claims.assign(verdict=claims.verdict.where(claims.evaluable, "not measured"))
    grid = shown.pivot_table(index=keys, columns=["configuration", "backend"], values="verdict", aggfunc="first",
                             sort=False)
    grid.columns = [f"{c}: {b}" for c, b in grid.columns]
    grid["robust"] = [("yes" if len(set(v)) == 1 else "no") if len(v) else "not measured"
                      for v in (row[row != "not measured"].dropna() for _, row in grid.iterrows())]
    return grid.reset_index()


def flip_lines(claims: pd.DataFrame) -> list[str]:
    """One line per claim and reading whose verdict changes between configurations or engines."""
    lines = []
    for (key, reading), g in claims[claims.evaluable].groupby(["claim", "reading"], sort=False):
        if g.verdict.nunique() < 2:
            continue
        by_config = g.groupby("configuration").verdict.nunique()
        by_engine = g.groupby("backend").verdict.nunique()
        where = []
        if (by_engine > 1).any():
            where.append("between configurations in " + ", ".join(sorted(by_engine[by_engine > 1].index)))
        if (by_config > 1).any():
            where.append("between engines under " + ", ".join(sorted(by_config[by_config > 1].index)))
        cells = ", ".join(f"{r.configuration}/{r.backend} {r.verdict}" for r in g.itertuples())
        lines.append(f"- **{g.text.iloc[0]}** [{reading}] flips {' and '.join(where)}: {cells}")
    return lines


def headline(df: pd.DataFrame) -> pd.DataFrame:
    """Final-round test return (mean over Table I) of the default reward without noise, per seed."""
    sel = df[(df.reward == "default") & (df.noise == "none") & (df.phase == "test") & (df.metric == "return")]
    last = sel[sel.episode == sel.groupby(["backend", "seed"]).episode.transform("max")]
    return last.groupby(["backend", "seed"]).value.mean().rename("final test return").reset_index()


def timing(ms: list[dict]) -> pd.DataFrame:
    done = [m for m in ms if m.get("status") == "completed"]
    rows = [{"backend": m["config"]["backend"], "wall": m["wall_seconds"], "physics": m["physics_seconds"],
             "evaluation": m.get("evaluation", {}).get("seconds", float("nan"))} for m in done]
    if not rows:
        return pd.DataFrame()
    t = pd.DataFrame(rows).groupby("backend").mean()
    t["physics share"] = t.physics / t.wall
    return t.round(3)


def verdict_counts(claims: pd.DataFrame, paper_protocol: pd.DataFrame | None) -> str:
    lines = []
    for label, table in (("all seeds", claims), (f"seeds 0-{PAPER_SEEDS - 1}", paper_protocol)):
        if table is None:
            continue
        for backend, g in table.groupby("backend"):
            counts = g.verdict.value_counts()
            lines.append(f"- {backend}, {label}: " + ", ".join(f"{counts.get(v, 0)} {v}" for v in VERDICTS))
    return "\n".join(lines)


def side_by_side(few: pd.DataFrame, many: pd.DataFrame, seeds_per_engine: dict[str, int]) -> pd.DataFrame:
    """Each claim's verdict at the paper's seeds beside the one at all of its engine's seeds."""
    keys = ["backend", "claim"]
    both = few.set_index(keys)[["text", "reading", "verdict"]].join(many.set_index(keys)[["verdict"]], rsuffix="_many")
    both = both.reset_index().rename(columns={"verdict": f"{PAPER_SEEDS} seeds", "verdict_many": "all seeds"})
    both["seeds"] = both.backend.map(seeds_per_engine)
    both["changed"] = (both[f"{PAPER_SEEDS} seeds"] != both["all seeds"]).map({True: "yes", False: ""})
    return both[["backend", "text", "reading", f"{PAPER_SEEDS} seeds", "seeds", "all seeds", "changed"]]


def transfer_lines(lost: pd.DataFrame) -> str:
    if lost.empty:
        return "one engine only: nothing to transfer to"
    lines = []
    for r in lost.to_dict(orient="records"):
        success, ret = (cell(r[f"{f} change"], r[f"{f} change_lo"], r[f"{f} change_hi"]) for f in ("success", "progress"))
        lines.append(f"- trained in {r['train']}, tested in {r['test']}, {r['set']} ({r['runs']} runs): "
                     f"success rate change {success}, mean R(tau) change {ret}")
    return "\n".join(lines)


def transfer_default(transfer: pd.DataFrame) -> str:
    sel = transfer[transfer.condition == "default-none"]
    if sel.empty:
        return "no default/none runs"
    shown = sel[["train", "test", "set", "runs"]].assign(
        success=[cell(*v) for v in zip(sel.success, sel.success_lo, sel.success_hi)],
        **{"mean R(tau)": [cell(*v) for v in zip(sel["progress"], sel.progress_lo, sel.progress_hi)]})
    return md(shown, index=False)


def md(df: pd.DataFrame, index: bool = True) -> str:
    return df.to_markdown(index=index, floatfmt=".3f")


def analyze(root: Path, out: Path, allow_incomplete: bool = False, variants: dict[str, Path] | None = None) -> Path:
    """Tables, figures, claims and REPORT.md from the files of ``root`` and of each variant tree
    (another PPO configuration's runs, named); steps no engine."""
    runs, ms, problems, df = load_tree(root, allow_incomplete)
    name = configuration_of(ms)
    frames, claims, three = {name: df}, [], []
    for variant, path in (variants or {}).items():
        if variant in frames:
            raise ValueError(f"variant name {variant!r} is taken by {'the main tree' if variant == name else 'another'}")
        frames[variant] = load_tree(path, allow_incomplete)[3]
    for config, frame in frames.items():
        claims.append(evaluate_claims(frame).assign(configuration=config))
        if int(frame.seed.max()) + 1 > PAPER_SEEDS:
            three.append(evaluate_claims(frame, seeds=PAPER_SEEDS).assign(configuration=config))
    all_claims = pd.concat(claims, ignore_index=True)
    main_claims = claims[0]
    out.mkdir(parents=True, exist_ok=True)
    tables = write_tables(df, out / "tables")
    write_figures(df, out / "figures")
    seeds = int(df.seed.max()) + 1
    all_claims.to_csv(out / "claims.csv", index=False)
    claims_figure(main_claims, out / "figures" / "claims.png")
    configuration_overlay(frames, out / "figures" / "fig5a_configurations.png")
    paper_protocol = three[0] if three and seeds > PAPER_SEEDS else None
    if three:
        pd.concat(three, ignore_index=True).to_csv(out / f"claims_{PAPER_SEEDS}seeds.csv", index=False)
    aggregate, improvement = write_aggregates(df, out / "tables", out / "figures")
    evaluations = load_evaluations(root, runs)
    general = generalisation(evaluations)
    general.to_csv(out / "generalisation.csv", index=False)
    transfer, lost = write_transfer(evaluations, out / "tables", out / "figures")
    head = headline(df)
    flips = flip_lines(all_claims)

    versions = ms[0].get("versions", {})
    commits = sorted({f"{m.get('git_commit', 'unknown')[:10]}{' (dirty)' if m.get('git_dirty') else ''}" for m in ms})
    lines = ["# stairbench report", ""]
    if problems:
        lines += [f"**Incomplete: {len(problems)} runs of the grid are missing, failed or damaged; every figure "
                  "below is computed without them.**", ""] + [f"- {p}" for p in problems] + [""]
    others = sorted({f"{r}-{n}" for r, n in df[["reward", "noise"]].drop_duplicates().itertuples(index=False)}
                    - {c.name for c in PAPER_CONDITIONS})
    if others:
        lines += [f"Conditions beyond the paper's six: {', '.join(others)}.  They appear in the learning-curve "
                  "figures and the aggregates (IQM, probability of improvement over `default` at the same noise); "
                  "they enter no claim, which are the paper's.", ""]
    lines += [
        f"Generated by `stairbench analyze {root}` from {len(ms)} completed runs of the PPO configuration "
        f"`{name}`, made at commit {', '.join(commits)}"
        + (", with the variant trees " + ", ".join(f"`{v}` ({p})" for v, p in (variants or {}).items()) if variants else "")
        + ".",
        f"Machine: {platform.platform()}, {platform.machine()}; packages: "
        + ", ".join(f"{k} {v}" for k, v in versions.items()), "",
        "## Summary", "",
        f"{len(set(all_claims.claim))} claim readings in {all_claims.backend.nunique()} engines under "
        f"{len(frames)} PPO configuration(s) ({', '.join(frames)}); "
        f"{int((verdict_grid(all_claims).robust == 'yes').sum())} have the same verdict everywhere "
        "(section \"Sensitivity\").  The verdicts that flip:", "",
        *(flips or ["- none"]), "",
        "## Headline: final test return of the default reward without noise", "",
        "Mean over the three Table I staircases at the last test round, per seed (target: >= 0.9 in at least "
        "2 of the paper's 3 seeds, 0-2, per engine).", "", md(head, index=False), "",
    ]
    for backend, g in head.groupby("backend"):
        first = g[g.seed < PAPER_SEEDS]
        n = int((first["final test return"] >= 0.9).sum())
        lines.append(f"- {backend}: {n} of seeds 0-{len(first) - 1} reach 0.9 -> "
                     f"**{'holds' if n >= 2 else 'does not hold'}**"
                     + (f"; {int((g['final test return'] >= 0.9).sum())} of all {len(g)} seeds" if len(g) > len(first)
                        else ""))
    lines += ["", "## Table I: evaluation staircases for this robot", "", md(tables["table1_staircases"], index=False)]
    for backend in sorted(df.backend.unique()):
        lines += ["", f"## Tables II and III ({backend}): I [m] and P/P_max of the default reward", "",
                  "Under each reading (`analysis/tables.py`): *every episode*, mean ± std over every episode "
                  "of every run (n = episodes); *converged*, one value per run (its last 20 learning episodes, "
                  "or its last test round), mean ± std over runs (n = runs).  I at the centroid G and at the "
                  "chassis origin; P/P_max over every step and over the steps while G is over the incline.", ""]
        for phase, title, paper in (("learning", "II", PAPER_TABLE_II), ("testing", "III", PAPER_TABLE_III)):
            key = f"table{2 if title == 'II' else 3}_{phase}_{backend}"
            near = tables[f"{key}_closeness"]
            lines += [f"{phase.capitalize()} (ours):", "", md(tables[key], index=False), "",
                      f"{phase.capitalize()} (paper, Table {title}):", "", md(paper_table(paper)), "",
                      "How near each reading's means and spreads lie to the paper's (mean over the four noise "
                      "levels of the absolute difference; nearest first; nearness is not correctness):", "",
                      md(near, index=False) if len(near) else "no readings", ""]
            for measure, g in near.groupby("paper measure") if len(near) else []:
                best = g.iloc[0]
                lines.append(f"- Table {title}, {measure}: nearest is *{best.reading}*, {best.measure}, "
                             f"{best['mean |ours - paper|, means']:.4f} from the paper's means on average"
                             + (f" (next: *{g.iloc[1].reading}*, {g.iloc[1].measure}, "
                                f"{g.iloc[1]['mean |ours - paper|, means']:.4f})" if len(g) > 1 else ""))
            lines.append("")
    lines += ["", "## The paper's claims", "",
              "Each run is reduced to one number per claim (its docstring in `analysis/claims.py` says which); "
              "values are 95% percentile bootstraps over runs, stratified by condition (rliable's method, "
              "scipy.stats.bootstrap).  **holds**: the interval lies where the claim says; **contradicted**: "
              "wholly where it says it should not; **inconclusive**: otherwise.  `figures/claims.png` plots them.",
              f"Configuration `{name}` below; every configuration's rows are in `claims.csv` (column "
              "`configuration`).", "",
              md(main_claims[["backend", "text", "reading", "where", "runs", "value", "ci_low", "ci_high", "verdict",
                              "detail"]], index=False), "", verdict_counts(main_claims, paper_protocol)]
    lines += ["", "## Convergence in episodes and in time steps", "",
              f"Per run, the episode from which its EMA-0.95 R(tau) stays at or above 95% of its final smoothed "
              f"value, and the time step at which that episode ended; mean [95% interval] over runs.  Paper: "
              f"~{PAPER_CONVERGENCE} episodes (band {list(CONVERGENCE_BAND)}), which at its "
              f"{PAPER_STEPS_PER_EPISODE} steps per episode (10,000 steps ~ 250 episodes) is "
              f"~{PAPER_CONVERGENCE * PAPER_STEPS_PER_EPISODE:,} steps.", "",
              md(convergence_table(frames), index=False), "",
              "Learning episodes per 10,000-step run (paper: ~250) and steps per learning episode (paper: ~40), "
              "mean [95% interval] over every run of the six conditions.  The count follows from the robot's "
              "speed and the policy's exploration, which the paper does not give; it is reported, not an anchor.",
              "", md(episode_counts(frames), index=False)]
    lines += ["", "## Sensitivity: every claim under every engine and PPO configuration", "",
              "`robust`: the same verdict in every column.  `figures/fig5a_configurations.png` overlays Fig. 5a "
              "of the configurations.", "", md(verdict_grid(all_claims), index=False)]
    if paper_protocol is not None:
        per_engine = (df.groupby("backend").seed.max() + 1).to_dict()
        lines += ["", f"### The claims at the paper's {PAPER_SEEDS} seeds and at all of each engine's seeds", "",
                  md(side_by_side(paper_protocol, main_claims, per_engine), index=False)]
    lines += ["", "## Aggregates (rliable): final test return per run", "",
              "IQM and mean over runs with 95% bootstrap intervals; probability that a run of reward X ends "
              "with a higher final test return than a run of reward Y (`tables/aggregates.md`, "
              "`figures/aggregates.png`).", "", md(aggregate, index=False), "", md(improvement, index=False)]
    lines += ["", "## Generalisation to unseen staircases", "",
              "Each final policy (deterministic) on the held-out grid spanning the generator's rise and angle "
              "ranges, none of them a Table I staircase, in its own engine.", "",
              md(summarise(general).reset_index(), index=False) if len(general) else "no policies", "",
              "## Sim-to-sim transfer", "",
              "Each final policy, deterministic, on Table I and on the held-out grid in every engine "
              "(`tables/transfer.md`, `figures/transfer.png`).  Each run is one sample: its success rate or "
              "mean return over the set's staircases; intervals are 95% bootstraps over runs.  The change is "
              "the same policy's figure in the other engine minus its figure in its own, paired by run and "
              "pooled over the conditions.", "", transfer_lines(lost), "",
              "Default reward without noise:", "", transfer_default(transfer),
              "", "## Wall time per run", "", md(timing(ms)) if ms else "", "",
              "## Figures", ""]
    lines += [f"- `{p.relative_to(out)}`" for p in sorted((out / "figures").glob("*.png"))]
    report = out / "REPORT.md"
    report.write_text("\n".join(lines) + "\n")
    return report
