"""``stairbench analyze RUNS``: tables, figures, claims, generalisation and REPORT.md."""

from __future__ import annotations

import platform
from pathlib import Path

import pandas as pd

from analysis.aggregates import write_aggregates
from analysis.claims import VERDICTS, evaluate_claims
from analysis.figures import claims_figure, write_figures
from analysis.generalisation import generalisation, summarise
from analysis.transfer import cell, write_transfer
from analysis.tables import PAPER_TABLE_II, PAPER_TABLE_III, paper_table, write_tables
from benchmark.conditions import grid
from benchmark.evaluation import load_evaluations
from benchmark.runner import DamagedRun, verify_run


PAPER_SEEDS = 3  # the paper's protocol: three training repetitions per condition


class IncompleteResults(ValueError):
    """A results tree that lacks, or holds damaged or failed, runs of its grid."""


def inventory(root: Path) -> tuple[dict[str, Path], list[dict], list[str]]:
    """Verified completed runs, their manifests, and one line per run that is missing, failed or damaged.

    The expected grid is the paper's six conditions for every engine found, each engine with as
    many seeds as its highest seed found (DART's baselines have 3 seeds, the others 10).
    """
    runs, manifests, problems, flagged = {}, [], [], set()
    for path in sorted(root.rglob("manifest.json")):
        run_dir = path.parent
        try:
            manifest = verify_run(run_dir)
        except DamagedRun as err:
            problems.append(f"damaged: {err}")
            flagged.add(run_dir)
            continue
        if manifest.get("status") != "completed":
            problems.append(f"failed: {run_dir} (status {manifest.get('status')!r}; see its manifest.json)")
            flagged.add(run_dir)
            continue
        runs[manifest["run"]] = run_dir
        manifests.append(manifest)
    if not manifests:
        raise FileNotFoundError(f"no completed runs under {root}" + (": " + "; ".join(problems) if problems else ""))
    for backend in sorted({m["config"]["backend"] for m in manifests}):
        seeds = max(m["config"]["seed"] for m in manifests if m["config"]["backend"] == backend) + 1
        for spec in grid([backend], ["paper"], seeds, manifests[0]["config"]["steps"]):
            if spec.relpath not in runs and root / spec.relpath not in flagged:
                problems.append(f"missing: {root / spec.relpath}")
    return runs, manifests, problems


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
    both = few.set_index(keys)[["text", "verdict"]].join(many.set_index(keys)[["verdict"]], rsuffix="_many")
    both = both.reset_index().rename(columns={"verdict": f"{PAPER_SEEDS} seeds", "verdict_many": "all seeds"})
    both["seeds"] = both.backend.map(seeds_per_engine)
    both["changed"] = (both[f"{PAPER_SEEDS} seeds"] != both["all seeds"]).map({True: "yes", False: ""})
    return both[["backend", "text", f"{PAPER_SEEDS} seeds", "seeds", "all seeds", "changed"]]


def transfer_lines(lost: pd.DataFrame) -> str:
    if lost.empty:
        return "one engine only: nothing to transfer to"
    lines = []
    for r in lost.to_dict(orient="records"):
        success, ret = (cell(r[f"{f} change"], r[f"{f} change_lo"], r[f"{f} change_hi"]) for f in ("success", "return"))
        lines.append(f"- trained in {r['train']}, tested in {r['test']}, {r['set']} ({r['runs']} runs): "
                     f"success rate change {success}, mean return change {ret}")
    return "\n".join(lines)


def transfer_default(transfer: pd.DataFrame) -> str:
    sel = transfer[transfer.condition == "default-none"]
    if sel.empty:
        return "no default/none runs"
    shown = sel[["train", "test", "set", "runs"]].assign(
        success=[cell(*v) for v in zip(sel.success, sel.success_lo, sel.success_hi)],
        **{"mean return": [cell(*v) for v in zip(sel["return"], sel.return_lo, sel.return_hi)]})
    return md(shown, index=False)


def md(df: pd.DataFrame, index: bool = True) -> str:
    return df.to_markdown(index=index, floatfmt=".3f")


def analyze(root: Path, out: Path, allow_incomplete: bool = False) -> Path:
    """Tables, figures, claims and REPORT.md from the files of ``root``; steps no engine."""
    runs, ms, problems = inventory(root)
    if problems and not allow_incomplete:
        raise IncompleteResults(f"{root} is incomplete or damaged ({len(problems)} runs); fix or rerun them, "
                                "or pass --allow-incomplete:\n  " + "\n  ".join(problems))
    df = pd.concat([pd.read_csv(d / "metrics.csv") for d in runs.values()], ignore_index=True)
    out.mkdir(parents=True, exist_ok=True)
    tables = write_tables(df, out / "tables")
    write_figures(df, out / "figures")
    seeds = int(df.seed.max()) + 1
    claims = evaluate_claims(df)
    claims.to_csv(out / "claims.csv", index=False)
    claims_figure(claims, out / "figures" / "claims.png")
    paper_protocol = evaluate_claims(df, seeds=PAPER_SEEDS) if seeds > PAPER_SEEDS else None
    if paper_protocol is not None:
        paper_protocol.to_csv(out / f"claims_{PAPER_SEEDS}seeds.csv", index=False)
    aggregate, improvement = write_aggregates(df, out / "tables", out / "figures")
    evaluations = load_evaluations(root, runs)
    general = generalisation(evaluations)
    general.to_csv(out / "generalisation.csv", index=False)
    transfer, lost = write_transfer(evaluations, out / "tables", out / "figures")
    head = headline(df)

    versions = ms[0].get("versions", {})
    commits = sorted({f"{m.get('git_commit', 'unknown')[:10]}{' (dirty)' if m.get('git_dirty') else ''}" for m in ms})
    lines = ["# stairbench report", ""]
    if problems:
        lines += [f"**Incomplete: {len(problems)} runs of the grid are missing, failed or damaged; every figure "
                  "below is computed without them.**", ""] + [f"- {p}" for p in problems] + [""]
    lines += [
        f"Generated by `stairbench analyze {root}` from {len(ms)} completed runs, made at commit "
        f"{', '.join(commits)}.",
        f"Machine: {platform.platform()}, {platform.machine()}; packages: "
        + ", ".join(f"{k} {v}" for k, v in versions.items()), "",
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
        lines += ["", f"## Tables II and III ({backend}): I [m] and P/P_max, mean ± std, default reward", "",
                  "Learning (ours):", "", md(tables[f"table2_learning_{backend}"]), "",
                  "Learning (paper, Table II):", "", md(paper_table(PAPER_TABLE_II)), "",
                  "Testing (ours):", "", md(tables[f"table3_testing_{backend}"]), "",
                  "Testing (paper, Table III):", "", md(paper_table(PAPER_TABLE_III))]
    lines += ["", "## The paper's claims", "",
              "Each run is reduced to one number per claim (its docstring in `analysis/claims.py` says which); "
              "values are 95% percentile bootstraps over runs, stratified by condition (rliable's method, "
              "scipy.stats.bootstrap).  **holds**: the interval lies where the claim says; **contradicted**: "
              "wholly where it says it should not; **inconclusive**: otherwise.  `figures/claims.png` plots them.",
              "", md(claims[["backend", "text", "where", "runs", "value", "ci_low", "ci_high", "verdict", "detail"]],
                     index=False), "", verdict_counts(claims, paper_protocol)]
    if paper_protocol is not None:
        per_engine = (df.groupby("backend").seed.max() + 1).to_dict()
        lines += ["", f"### The claims at the paper's {PAPER_SEEDS} seeds and at all of each engine's seeds", "",
                  md(side_by_side(paper_protocol, claims, per_engine), index=False)]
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
